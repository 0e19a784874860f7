#include "core/sim/energy.h"

#include <gtest/gtest.h>

#include "core/config/config.h"

namespace tsrl {
namespace {

// Paper model with the calibrated constants: P = 0.04 g^2 + 4e-6 a^3 (J/min, m/min).
EnergyModel Paper() { return EnergyModel(LoadConfig({}, {}).energy); }

TEST(GroundSpeed, TailHeadAndCrosswind) {
  const double a = 500;
  EXPECT_DOUBLE_EQ(GroundSpeed(a, 100, 0), 600);   // tailwind adds
  EXPECT_DOUBLE_EQ(GroundSpeed(a, -100, 0), 400);  // headwind subtracts
  EXPECT_DOUBLE_EQ(GroundSpeed(a, 0, 300), 400);   // crab angle: sqrt(500^2 - 300^2)
  EXPECT_DOUBLE_EQ(GroundSpeed(a, 100, 300), 500);
  EXPECT_DOUBLE_EQ(GroundSpeed(a, -600, 0), 0);  // the wind wins: floored at 0
  EXPECT_DOUBLE_EQ(GroundSpeed(a, 0, 600), 0);   // cannot hold the track
  EXPECT_DOUBLE_EQ(GroundSpeed(0, 0, 0), 0);
}

TEST(WindComponents, SplitAlongAndAcrossTheTrack) {
  double along, cross;
  WindComponents({100, 0}, 1, 0, &along, &cross);  // east track, wind to the east
  EXPECT_DOUBLE_EQ(along, 100);
  EXPECT_DOUBLE_EQ(cross, 0);
  WindComponents({0, 50}, 1, 0, &along, &cross);  // wind to the north, left of the track
  EXPECT_DOUBLE_EQ(along, 0);
  EXPECT_DOUBLE_EQ(cross, 50);
}

TEST(PaperPower, IsK1GroundSquaredPlusK2AirCubed) {
  EnergyModel m = Paper();
  EXPECT_DOUBLE_EQ(m.Power(600, 500), 0.04 * 600 * 600 + 4e-6 * 500 * 500 * 500);  // 14900
  EXPECT_DOUBLE_EQ(m.Power(400, 500), 6900);
  EXPECT_DOUBLE_EQ(m.Power(0, 500), 500);  // no progress against the wind: airspeed term only
  EXPECT_DOUBLE_EQ(m.HoverPower(0), 0);    // the paper's form has no hover term
  // docs/model.md §5.1: 36 km/h = 600 m/min draws ~15 kJ/min (250 W).
  EXPECT_NEAR(m.Power(600, 600) / 60, 254.4, 0.1);
}

TEST(RotaryWingPower, MatchesZengXuZhang2019) {
  Config c = LoadConfig({}, {"energy.model=rotary-wing"});
  EnergyModel m(c.energy);
  EXPECT_DOUBLE_EQ(m.ground_coef(), 0);
  auto watts = [&](double ms) { return m.AirPower(ms * 60) / 60; };
  EXPECT_NEAR(watts(0), 168.5, 0.2);  // hover
  EXPECT_NEAR(watts(10), 126.0, 0.2);
  EXPECT_NEAR(watts(20), 178.3, 0.3);
  EXPECT_NEAR(watts(30), 356.3, 0.5);
}

TEST(EstimateLeg, TimeAndEnergyUnderWind) {
  EnergyModel m = Paper();
  const double a = 500, air = m.AirPower(a);
  LegCost tail = EstimateLeg(m, {0, 0}, {1000, 0}, {100, 0}, a, air);
  EXPECT_DOUBLE_EQ(tail.time_min, 1000.0 / 600);
  EXPECT_DOUBLE_EQ(tail.energy_j, 14900 * 1000.0 / 600);
  LegCost head = EstimateLeg(m, {1000, 0}, {0, 0}, {100, 0}, a, air);
  EXPECT_DOUBLE_EQ(head.time_min, 2.5);
  EXPECT_DOUBLE_EQ(head.energy_j, 6900 * 2.5);
  LegCost blocked = EstimateLeg(m, {0, 0}, {0, 1000}, {0, -700}, a, air);
  EXPECT_TRUE(std::isinf(blocked.energy_j));
  // Per metre the paper model favours slow ground speed: 0.04 g + k2 a^3 / g.
  EXPECT_LT(EstimateLeg(m, {0, 0}, {1000, 0}, {0, 0}, 350, m.AirPower(350)).energy_j,
            EstimateLeg(m, {0, 0}, {1000, 0}, {0, 0}, 500, air).energy_j);
}

}  // namespace
}  // namespace tsrl
