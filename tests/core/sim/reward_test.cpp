// The velocity controller's micro reward (docs/model.md §12.2), hand-computed. Default preset:
// v_max 500 m/min, P = 0.04 g^2 + 4e-6 a^3 J/min (10 500 J/min at v_max in calm air), charging
// 0.277778 kW = 16 666.7 J/min, w_o 200, w_e 1e-5 cents/J.

#include "core/sim/reward.h"

#include <gtest/gtest.h>

#include "sim_fixture.h"

namespace tsrl {
namespace {

using testing::kStart;
using testing::ScenarioBuilder;
using testing::SimConfig;

constexpr double kChargeJPerMin = 0.277778 * 60 * 1000;

double StepReward(SensingEnv& env, const MicroPrices& prices, double airspeed) {
  BeforeStep before;
  before.stranded = env.uav_stranded(0);
  const double t0 = env.now();
  std::vector<double> a(env.num_uavs(), airspeed);
  env.MicroStep(a);
  return MicroReward(prices, env, 0, before, t0, -1);
}

TEST(MicroReward, ProfitProfilePricesDeliveriesEnergyAndBusyMinutesAtJsPrices) {
  Config c = SimConfig(1, 0, {"low.reward.profile=profit", "low.reward.minute_value=2"});
  ScenarioBuilder b(c);
  b.Order(2000, 0, 300, 900);  // calm: 4 min out, delivered, then 1 of the 4 min home
  SensingEnv env(c);
  env.Reset(b.Build());
  MicroPrices prices = MicroPrices::FromConfig(c);
  EXPECT_EQ(prices.minute_value, 2);
  const double energy = 5 * 10500.0;
  const double expected = 200 - 1e-5 * energy - 2 * (5 + energy / kChargeJPerMin);  // 183.175
  EXPECT_NEAR(StepReward(env, prices, 500), expected, 1e-3);
  // Home in the next step: 3 min of flight, no delivery.
  const double home = 3 * 10500.0;
  EXPECT_NEAR(StepReward(env, prices, 500), -1e-5 * home - 2 * (3 + home / kChargeJPerMin), 1e-3);
}

TEST(MicroReward, AStrandedUavCostsTheMinutesLeftInItsDay) {
  Config c = SimConfig(1, 0,
                       {"low.reward.profile=profit", "low.reward.minute_value=2",
                        "uav.reserve_fraction=0", "uav.battery_kj=100"});
  ScenarioBuilder b(c);
  b.Order(2000, 0, 300, 900);  // calm in step 0: delivered, and 1500 m from home at its end
  for (int k = 1; k < 192; ++k) b.WindAtStep(k, {600, 0});  // then a headwind above v_max
  SensingEnv env(c);
  env.Reset(b.Build());
  MicroPrices prices = MicroPrices::FromConfig(c);
  double r = StepReward(env, prices, 500);
  for (int k = 0; k < 40 && !env.uav_stranded(0); ++k) r = StepReward(env, prices, 500);
  ASSERT_TRUE(env.uav_stranded(0));
  // Held at 500 J/min, it runs out; that step carries the rest of its day (to 22:00) at
  // 2 cents a minute, besides at most 5 min of flight and 2500 J.
  const double lost = 2 * (1320 - env.now());
  EXPECT_LE(r, -lost);
  EXPECT_GT(r, -lost - 2 * (5 + 2500 / kChargeJPerMin) - 1e-5 * 2500 - 1e-6);
}

TEST(MicroReward, EnergySaverProfileKeepsTheOperatorsPrices) {
  Config c = SimConfig(1, 0,
                       {"low.reward.profile=energy-saver", "low.reward.energy_per_kj=0.3",
                        "low.reward.time_per_min=2", "low.reward.queue_time_per_min=0",
                        "low.reward.delivery_bonus=200", "low.reward.late_per_min=0"});
  ScenarioBuilder b(c);
  b.Order(2000, 0, 300, 900);
  SensingEnv env(c);
  env.Reset(b.Build());
  EXPECT_NEAR(StepReward(env, MicroPrices::FromConfig(c), 500), 200 - 0.3 * 52.5 - 2 * 5, 1e-6);
}

TEST(MicroReward, SensingEarnsTheCoverageItAdds) {
  Config c = SimConfig(
      1, 1, {"low.reward.profile=profit", "low.reward.minute_value=0", "sensing.duration_min=0"});
  ScenarioBuilder b(c);
  b.Task(1000, 0, kStart, kStart + 600);
  SensingEnv env(c);
  env.Reset(b.Build());
  env.ApplyDispatch({0, 0});
  const double phi_before = env.coverage().Phi();
  const double r = StepReward(env, MicroPrices::FromConfig(c), 500);
  const double gain = env.coverage().Phi() - phi_before;
  ASSERT_GT(gain, 0);
  EXPECT_NEAR(r, 2000 * gain - 1e-5 * env.uav_step(0).energy_j, 1e-6);
}

}  // namespace
}  // namespace tsrl
