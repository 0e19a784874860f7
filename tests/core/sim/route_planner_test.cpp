// The feasibility estimator and cheapest insertion on their own (docs/model.md §8, §9), with
// hand-computed costs. Default preset: v_max 500 m/min, P = 0.04 g^2 + 4e-6 a^3 J/min, battery
// 1000 kJ, reserve 200 kJ, hover 1 min.

#include "core/sim/route_planner.h"

#include <gtest/gtest.h>

#include <cmath>

#include "sim_fixture.h"

namespace tsrl {
namespace {

using testing::SimConfig;

UavState FlyingUav(Vec2 pos, double battery_j, std::vector<Waypoint> route) {
  UavState u;
  u.pos = pos;
  u.battery_j = battery_j;
  u.status = UavStatus::kReturning;
  u.route = std::move(route);
  return u;
}

Waypoint Depot() { return {{0, 0}, WaypointKind::kDepot, -1}; }

SensingTask TaskAt(Vec2 pos, double window_end) {
  SensingTask t;
  t.pos = pos;
  t.window_start = 0;
  t.window_end = window_end;
  return t;
}

TEST(RoutePlanner, CalmLegCostsTimeAndEnergyAtThePlanningAirspeed) {
  RoutePlanner planner(SimConfig(1, 0, {"low.plan_speed_mode=fixed"}));
  planner.set_planning_airspeed(350);
  // g = a = 350 m/min: P = 0.04 * 350^2 + 4e-6 * 350^3 = 4900 + 171.5 J/min; 3500 m in 10 min.
  LegCost leg = planner.PlanLeg({0, 0}, {3500, 0}, {0, 0});
  EXPECT_NEAR(leg.time_min, 10, 1e-12);
  EXPECT_NEAR(leg.energy_j, 50715, 1e-6);
  LegCost fast = planner.FastLeg({3500, 0}, 3500, {0, 0});  // v_max: 7 min at 10000 + 500 J/min
  EXPECT_NEAR(fast.time_min, 7, 1e-12);
  EXPECT_NEAR(fast.energy_j, 73500, 1e-6);
}

TEST(RoutePlanner, HeadwindLegsArePlannedFastEnoughToKeepTheGroundSpeedFloor) {
  RoutePlanner planner(SimConfig(1, 0));  // floor 0.35 v_max = 175 m/min
  planner.set_planning_airspeed(350);
  // 300 m/min straight against: 350 would give g = 50, so the plan flies a = 475 for g = 175.
  LegCost leg = planner.PlanLeg({0, 0}, {1750, 0}, {-300, 0});
  EXPECT_NEAR(leg.time_min, 10, 1e-9);
  EXPECT_NEAR(leg.energy_j, (0.04 * 175 * 175 + 4e-6 * 475 * 475 * 475) * 10, 1e-6);
  // Wind stronger than v_max blocks the leg: infinite cost, so nothing is ever planned over it.
  EXPECT_TRUE(std::isinf(planner.PlanLeg({0, 0}, {1000, 0}, {-600, 0}).energy_j));
}

TEST(RoutePlanner, RangeModeCostsARouteAtVmaxWhenAFullBatteryCoversIt) {
  RoutePlanner planner(SimConfig(1, 0, {"low.plan_speed_mode=range"}));
  planner.set_planning_airspeed(350);
  ASSERT_TRUE(planner.two_speed_plan());
  // 10 km out and back at v_max: 21 J/m * 20 000 m = 420 kJ, + 200 kJ reserve fits 1000 kJ.
  EXPECT_NEAR(planner.RoundTripEnergy({10000, 0}, {0, 0}), 420000, 1e-6);
  // 19.1 km: 802 kJ at v_max would not fit a full battery, so the 0.7 v_max plan (14.49 J/m).
  EXPECT_NEAR(planner.RoundTripEnergy({19100, 0}, {0, 0}), 14.49 * 38200, 1e-3);
  planner.set_planning_airspeed(500);
  EXPECT_FALSE(planner.two_speed_plan());  // max plans at v_max only
}

TEST(RoutePlanner, CheapestInsertionTakesTheLegThatAddsLeastDistance) {
  RoutePlanner planner(SimConfig(1, 1));
  // UAV at (0, 1000) heading to a delivery at (4000, 1000), then home. A task at (2000, 1500)
  // adds sqrt(2000^2 + 500^2) * 2 - 4000 = 123.1 m on the first leg and much more on the way
  // home, so it goes before the delivery.
  UavState u = FlyingUav({0, 1000}, 1e6, {{{4000, 1000}, WaypointKind::kDelivery, 0}, Depot()});
  RoutePlan plan;
  plan.Reserve(3);
  planner.PlanRoute(u, 400, {0, 0}, &plan);
  EXPECT_EQ(plan.num_points, 3);
  EXPECT_NEAR(plan.total_length, 4000 + std::hypot(4000, 1000), 1e-9);
  Insertion ins = planner.CheapestInsertion(u, plan, TaskAt({2000, 1500}, 1300));
  EXPECT_EQ(ins.position, 0);
  EXPECT_NEAR(ins.added_m, 2 * std::hypot(2000, 500) - 4000, 1e-9);
  EXPECT_NEAR(ins.direct_m, std::hypot(2000, 500), 1e-9);
  EXPECT_TRUE(ins.feasible);
}

TEST(RoutePlanner, InsertionIsInfeasibleWhenTheBatteryOrTheWindowCannotTakeIt) {
  RoutePlanner planner(SimConfig(1, 1));
  UavState u = FlyingUav({1000, 0}, 1e6, {Depot()});
  RoutePlan plan;
  plan.Reserve(3);
  planner.PlanRoute(u, 400, {0, 0}, &plan);
  const SensingTask task = TaskAt({5000, 0}, 1300);
  // Detour home via (5000, 0): 4000 + 5000 m at 21 J/m plus 1 min hovering in calm air (0 J).
  const double need = 21 * 9000;
  u.battery_j = 200000 + need + 1;
  EXPECT_TRUE(planner.CheapestInsertion(u, plan, task).feasible);
  u.battery_j = 200000 + need - 1;
  EXPECT_FALSE(planner.CheapestInsertion(u, plan, task).feasible);
  // Reached at 400 + 8 min: a window closing at 408 is missed (half-open), 408.1 is not.
  u.battery_j = 1e6;
  EXPECT_FALSE(planner.CheapestInsertion(u, plan, TaskAt({5000, 0}, 408)).feasible);
  EXPECT_TRUE(planner.CheapestInsertion(u, plan, TaskAt({5000, 0}, 408.1)).feasible);
}

TEST(RoutePlanner, AHoveredTaskIsNotSplitByAnInsertion) {
  RoutePlanner planner(SimConfig(1, 2));
  UavState u = FlyingUav({3000, 0}, 1e6, {{{3000, 0}, WaypointKind::kSensing, 0}, Depot()});
  u.hover_left = 0.5;
  RoutePlan plan;
  plan.Reserve(4);
  planner.PlanRoute(u, 400, {0, 0}, &plan);
  EXPECT_EQ(plan.first_insert, 1);
  Insertion ins = planner.CheapestInsertion(u, plan, TaskAt({3000, 10}, 1300));
  EXPECT_EQ(ins.position, 1);  // after the task being hovered, never before it
}

TEST(RoutePlanner, MarginsAreZeroWhenLandedAndAFullBatteryShortWhenBlocked) {
  RoutePlanner planner(SimConfig(1, 0));
  UavState landed;
  landed.battery_j = 5e5;
  EXPECT_EQ(planner.PlannedMarginJ(landed, {0, 0}), 0);
  UavState u = FlyingUav({5000, 0}, 5e5, {Depot()});
  // 5 km home at v_max in calm air: 105 kJ; margin 500 - 200 - 105 = 195 kJ.
  EXPECT_NEAR(planner.PlannedMarginJ(u, {0, 0}), 195000, 1e-6);
  EXPECT_NEAR(planner.MarginAtMaxJ(u, {0, 0}), 195000, 1e-6);
  EXPECT_EQ(planner.PlannedMarginJ(u, {600, 0}), -1e6);  // home lies against a 600 m/min wind
}

}  // namespace
}  // namespace tsrl
