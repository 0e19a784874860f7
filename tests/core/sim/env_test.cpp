// Hand-computed cases for the SensUAV rules (docs/model.md). Constants of the default preset:
// v_max = 30 km/h = 500 m/min, P = 0.04 g^2 + 4e-6 a^3 J/min (500 J/min from the airspeed term
// at v_max), battery 1000 kJ, reserve 200 kJ, charging 16 666.7 J/min, micro step 5 min.

#include "core/sim/env.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>

#include "core/sim/reward.h"
#include "sim_fixture.h"

namespace tsrl {
namespace {

using testing::kStart;
using testing::ScenarioBuilder;
using testing::SimConfig;

class Events : public EventSink {
 public:
  void OnEvent(const SimEvent& e) override { events.push_back(e); }
  std::vector<SimEvent> Of(EventType type) const {
    std::vector<SimEvent> out;
    for (const auto& e : events)
      if (e.type == type) out.push_back(e);
    return out;
  }
  std::vector<SimEvent> events;
};

constexpr double kVmax = 500;
constexpr double kAir = 500;  // 4e-6 * 500^3
constexpr double kChargeRate = 0.277778 * 60 * 1000;

std::vector<double> AllAt(const SensingEnv& env, double a) {
  return std::vector<double>(env.num_uavs(), a);
}

void Step(SensingEnv& env, double a = kVmax) {
  auto v = AllAt(env, a);
  env.MicroStep(v);
}

TEST(Flight, MidStepArrivalsAreHandledAtTheirExactTimesWithEnergySplitAcrossLegs) {
  Config c = SimConfig(1, 0);
  ScenarioBuilder b(c);
  b.Order(1000, 0, 300, 600).Wind({100, 0});  // wind toward the east: tailwind out, headwind back
  const DayScenario& day = b.Build();
  SensingEnv env(c);
  Events ev;
  env.set_event_sink(&ev);
  env.Reset(day);
  ASSERT_EQ(env.uav_status(0), UavStatus::kDelivering);  // assigned at the episode start
  Step(env);
  // Out: g = 600, 1000/600 min at 0.04*600^2 + 500 = 14900 J/min. Back: g = 400, 2.5 min at 6900.
  const double t_out = 1000.0 / 600, e_out = 14900 * t_out, t_back = 2.5, e_back = 6900 * 2.5;
  auto delivered = ev.Of(EventType::kOrderDelivered);
  ASSERT_EQ(delivered.size(), 1u);
  EXPECT_NEAR(delivered[0].t_min, kStart + t_out, 1e-9);
  auto landed = ev.Of(EventType::kChargeStart);
  ASSERT_EQ(landed.size(), 1u);
  EXPECT_NEAR(landed[0].t_min, kStart + t_out + t_back, 1e-9);
  EXPECT_NEAR(env.metrics().energy_j, e_out + e_back, 1e-6);
  EXPECT_NEAR(env.uav_step(0).energy_j, e_out + e_back, 1e-6);
  EXPECT_NEAR(env.uav_step(0).flight_min, t_out + t_back, 1e-9);
  EXPECT_EQ(env.uav_status(0), UavStatus::kIdle);
  // Landed for the rest of the step: charged for 5 - t_out - t_back minutes.
  double charged = kChargeRate * (5 - t_out - t_back);
  EXPECT_NEAR(env.uav_battery_j(0), 1e6 - e_out - e_back + charged, 1e-6);
  EXPECT_EQ(env.metrics().orders_done, 1);
  EXPECT_EQ(env.metrics().orders_late, 0);
}

TEST(Flight, CrosswindCrabsAndStrongWindStopsProgress) {
  Config c = SimConfig(1, 0);
  ScenarioBuilder b(c);
  b.Order(0, 4000, 300, 900).Wind({300, 0});  // wind across a north-bound track
  SensingEnv env(c);
  env.Reset(b.Build());
  Step(env);
  // g = sqrt(500^2 - 300^2) = 400 m/min: 2000 m north after one step, energy 0.04*400^2 + 500.
  EXPECT_NEAR(env.uav_position(0).y, 2000, 1e-9);
  EXPECT_NEAR(env.uav_position(0).x, 0, 1e-9);
  EXPECT_NEAR(env.uav_step(0).energy_j, (6400 + kAir) * 5, 1e-6);
  EXPECT_NEAR(env.uav_step(0).groundspeed_mpm, 400, 1e-9);

  // A headwind stronger than the airspeed: no progress, only the airspeed term is paid.
  ScenarioBuilder s(c);
  s.Order(4000, 0, 300, 900).WindAtStep(1, {-600, 0});
  SensingEnv stuck(c);
  stuck.Reset(s.Build());
  Step(stuck);  // calm: 2500 m east
  Step(stuck);  // blocked
  EXPECT_NEAR(stuck.uav_position(0).x, 2500, 1e-9);
  EXPECT_NEAR(stuck.uav_step(0).energy_j, kAir * 5, 1e-9);
  EXPECT_EQ(stuck.uav_step(0).groundspeed_mpm, 0);
}

TEST(Flight, AUavStuckAgainstAStormRunsOutAndIsStrandedWithExactAccounting) {
  // A 101 kJ battery; the wind turns to 700 m/min toward the east (stronger than the airspeed)
  // while the UAV is east of the depot, so home lies upwind and cannot be reached.
  Config c = SimConfig(1, 0, {"uav.battery_kj=101"});
  ScenarioBuilder b(c);
  b.Order(1600, 0, 300, 1300);
  for (int s = 1; s < 192; ++s) b.WindAtStep(s, {700, 0});
  SensingEnv env(c);
  env.Reset(b.Build());
  Step(env);  // calm: delivers at 06:03.2 and is 700 m out on the way home at 06:05
  ASSERT_EQ(env.metrics().orders_done, 1);
  EXPECT_NEAR(env.uav_position(0).x, 700, 1e-9);
  Step(env);  // forced return (home unreachable), stuck, paying only the airspeed term
  EXPECT_EQ(env.uav_status(0), UavStatus::kLowBatteryReturn);
  EXPECT_NEAR(env.uav_position(0).x, 700, 1e-9);
  EXPECT_NEAR(env.uav_step(0).energy_j, kAir * 5, 1e-9);
  int steps = 1;
  while (!env.uav_stranded(0) && !env.done()) {
    Step(env);
    ++steps;
  }
  ASSERT_TRUE(env.uav_stranded(0));
  // 101 kJ - 5 min * 10.5 kJ/min = 48.5 kJ at 2.5 kJ per stuck step: out during the 20th step.
  EXPECT_EQ(steps, 20);
  EXPECT_EQ(env.uav_battery_j(0), 0);
  EXPECT_EQ(env.metrics().uavs_stranded, 1);
  EXPECT_NEAR(env.metrics().energy_j, 101000, 1e-6);  // all it held, not more
  Step(env);
  EXPECT_EQ(env.uav_step(0).energy_j, 0);
  EXPECT_NEAR(env.uav_position(0).x, 700, 1e-9);
}

TEST(Flight, CommandedAirspeedIsClampedToTheLimit) {
  Config c = SimConfig(1, 0);
  ScenarioBuilder b(c);
  b.Order(10000, 0, 300, 900);
  SensingEnv env(c);
  env.Reset(b.Build());
  Step(env, 9999);
  EXPECT_NEAR(env.uav_position(0).x, 2500, 1e-9);
  EXPECT_EQ(env.uav_step(0).airspeed_mpm, kVmax);
}

TEST(Orders, LifecycleLatenessAndTimeouts) {
  Config c = SimConfig(1, 0);
  ScenarioBuilder b(c);
  // 5000 m away: out 10 min, so delivered at 06:10. Its deadline is 06:07.
  b.Order(5000, 0, 300, kStart + 7);
  // Released at 06:00, deadline 06:12, served after the first trip returns (06:20): late.
  b.Order(1000, 0, kStart, kStart + 12);
  SensingEnv env(c);
  Events ev;
  env.set_event_sink(&ev);
  env.Reset(b.Build());
  while (!env.done()) Step(env);
  const EpisodeMetrics& m = env.metrics();
  EXPECT_EQ(m.orders_total, 2);
  EXPECT_EQ(m.orders_done, 2);  // late orders still count
  EXPECT_EQ(m.orders_late, 2);
  EXPECT_EQ(m.orders_timed_out, 2);
  auto late = ev.Of(EventType::kOrderLate);
  ASSERT_EQ(late.size(), 2u);
  EXPECT_NEAR(late[0].t_min, kStart + 7, 1e-9);  // at the deadline, while carried by UAV 0
  EXPECT_EQ(late[0].uav, 0);
  EXPECT_NEAR(late[1].t_min, kStart + 12, 1e-9);  // still in the queue
  EXPECT_EQ(late[1].uav, -1);
  auto delivered = ev.Of(EventType::kOrderDelivered);
  ASSERT_EQ(delivered.size(), 2u);
  EXPECT_NEAR(delivered[0].t_min, kStart + 10, 1e-9);
  EXPECT_EQ(delivered[1].order, 1);
  EXPECT_DOUBLE_EQ(m.delivery_profit, 400);
}

TEST(Orders, OrdersReleasedBeforeTheStartAreQueuedAndLaterOnesWait) {
  Config c = SimConfig(1, 0);
  ScenarioBuilder b(c);
  b.Order(1000, 0, kStart + 7, kStart + 200);  // released mid-step 2
  SensingEnv env(c);
  env.Reset(b.Build());
  EXPECT_EQ(env.uav_status(0), UavStatus::kIdle);
  EXPECT_EQ(env.pending_orders(), 0);
  Step(env);  // 06:05: not yet released
  EXPECT_EQ(env.uav_status(0), UavStatus::kIdle);
  Step(env);  // 06:10: released at 06:07, assigned at the end of the step
  EXPECT_EQ(env.uav_status(0), UavStatus::kDelivering);
}

TEST(Orders, FifoToIdleUavsInIndexOrderSkippingOrdersTheyCannotAfford) {
  Config c = SimConfig(2, 0);
  ScenarioBuilder b(c);
  // Order 0 is 40 km away: 80 km round trip at 21 J/m is 1.68 MJ, never affordable at v_max.
  b.Order(40000, 0, 100, 900);
  b.Order(1000, 0, 200, 900);
  b.Order(0, 1000, 250, 900);
  b.Order(0, -1000, 260, 900);
  SensingEnv env(c);
  Events ev;
  env.set_event_sink(&ev);
  env.Reset(b.Build());
  auto assigned = ev.Of(EventType::kOrderAssigned);
  ASSERT_EQ(assigned.size(), 2u);
  EXPECT_EQ(assigned[0].uav, 0);
  EXPECT_EQ(assigned[0].order, 1);  // the earliest affordable order
  EXPECT_EQ(assigned[1].uav, 1);
  EXPECT_EQ(assigned[1].order, 2);
  EXPECT_EQ(env.pending_orders(), 2);  // the unaffordable one and the last one wait
}

TEST(Feasibility, RoundTripPlusReserveMustFitTheBattery) {
  // Calm, v_max: 0.04*500 + 500/500 = 21 J per metre, so 800 kJ above the reserve covers a
  // round trip of 38 095 m: 19 000 m away is feasible, 19 100 m is not.
  for (auto [x, feasible] : {std::pair{19000.0, true}, std::pair{19100.0, false}}) {
    Config c = SimConfig(1, 0);
    ScenarioBuilder b(c);
    b.Order(x, 0, 300, 1300);
    SensingEnv env(c);
    env.Reset(b.Build());
    EXPECT_EQ(env.uav_status(0) == UavStatus::kDelivering, feasible) << x;
  }
  // Planning at 0.7 v_max (350 m/min, 0.04*350 + 4e-6*350^2 = 14.49 J/m) makes 19 100 m feasible.
  Config c = SimConfig(1, 0);
  ScenarioBuilder b(c);
  b.Order(19100, 0, 300, 1300);
  SensingEnv env(c);
  env.set_planning_airspeed(350);
  env.Reset(b.Build());
  EXPECT_EQ(env.uav_status(0), UavStatus::kDelivering);
}

// low.plan_speed_mode = range: a trip a full battery covers at v_max is planned at v_max (so a
// half-charged UAV waits to charge instead of leaving on a trip it could only make slowly); only
// trips v_max can never make are planned at the planning airspeed.
TEST(Feasibility, RangeModePlansOrdinaryTripsAtVmaxAndLongOnesSlow) {
  for (const char* mode : {"range", "fixed"}) {
    SCOPED_TRACE(mode);
    Config c = SimConfig(1, 0, {std::string("low.plan_speed_mode=") + mode});
    ScenarioBuilder b(c);
    b.Order(10000, 0, 300, 1300).Order(10000, 0, kStart + 40, 1300);
    SensingEnv env(c);
    env.set_planning_airspeed(350);
    env.Reset(b.Build());
    for (int k = 0; k < 8; ++k) Step(env);  // out and back at v_max: 420 kJ, home at 06:40
    ASSERT_EQ(env.metrics().orders_done, 1);
    EXPECT_NEAR(env.uav_battery_j(0), 580000, 1);
    // The second order's round trip: 420 kJ at v_max (fits a full battery), 290 kJ at 0.7 v_max.
    if (std::string(mode) == "range") {
      EXPECT_EQ(env.uav_status(0), UavStatus::kIdle);  // 420 + 200 > 580: it charges first
      Step(env);
      Step(env);
      EXPECT_EQ(env.uav_status(0), UavStatus::kDelivering);  // 580 + 10 min of charging
    } else {
      EXPECT_EQ(env.uav_status(0), UavStatus::kDelivering);  // 290 + 200 <= 580: it goes now
    }
  }
  // Beyond v_max's full-battery range the planning airspeed decides (19 100 m: see above).
  Config c = SimConfig(1, 0, {"low.plan_speed_mode=range"});
  ScenarioBuilder b(c);
  b.Order(19100, 0, 300, 1300);
  SensingEnv env(c);
  env.set_planning_airspeed(350);
  env.Reset(b.Build());
  EXPECT_EQ(env.uav_status(0), UavStatus::kDelivering);
}

TEST(ForcedReturn, FlyingFasterThanPlannedBringsTheOrderBack) {
  // Planned at 0.7 v_max (0.04*350 + 4e-6*350^2 = 14.49 J/m), flown at v_max (21 J/m). The order
  // is 27 km east: 54 km * 14.49 + 200 kJ = 982 kJ fits the battery at the planning speed.
  Config c = SimConfig(1, 0);
  ScenarioBuilder b(c);
  b.Order(27000, 0, 300, 1300);
  SensingEnv env(c);
  Events ev;
  env.set_event_sink(&ev);
  env.set_planning_airspeed(350);
  env.Reset(b.Build());
  ASSERT_EQ(env.uav_status(0), UavStatus::kDelivering);
  // After x metres the battery is 1e6 - 21x; the check fails once that is below
  // 200 kJ + 14.49x, i.e. beyond x = 22 542 m. It runs at step starts: x = 25 000 m at step 11.
  for (int k = 0; k < 10; ++k) Step(env);
  EXPECT_EQ(env.uav_status(0), UavStatus::kDelivering);
  EXPECT_TRUE(ev.Of(EventType::kForcedReturn).empty());
  Step(env, 350);  // forced home at the start of this step; it flies home at 0.7 v_max
  auto forced = ev.Of(EventType::kForcedReturn);
  ASSERT_EQ(forced.size(), 1u);
  EXPECT_NEAR(forced[0].t_min, kStart + 50, 1e-9);
  EXPECT_NEAR(forced[0].pos.x, 25000, 1e-6);
  EXPECT_EQ(env.uav_status(0), UavStatus::kLowBatteryReturn);
  EXPECT_EQ(env.uav_carried_order(0), 0);  // still on board until it lands
  ASSERT_EQ(env.uav_route(0).size(), 1u);
  EXPECT_EQ(env.uav_route(0)[0].kind, WaypointKind::kDepot);
  while (env.uav_status(0) == UavStatus::kLowBatteryReturn) Step(env, 350);
  auto returned = ev.Of(EventType::kOrderReturned);
  ASSERT_EQ(returned.size(), 1u);
  EXPECT_NEAR(returned[0].t_min, kStart + 50 + 25000.0 / 350, 1e-9);
  EXPECT_EQ(env.pending_orders(), 1);  // queued again
  EXPECT_EQ(env.uav_status(0), UavStatus::kCharging);
  // 475 kJ at the turn, 25 km home at 14.49 J/m: 112.75 kJ left (plus charging since landing).
  EXPECT_GT(env.uav_battery_j(0), 112750 - 1);
  EXPECT_EQ(env.metrics().forced_returns, 1);
  EXPECT_EQ(env.metrics().uavs_stranded, 0);
  EXPECT_EQ(env.metrics().orders_done, 0);
}

TEST(ForcedReturn, DroppedSensingTasksGoBackToThePool) {
  Config c = SimConfig(1, 1);
  ScenarioBuilder b(c);
  b.Task(27000, 0, kStart, kStart + 900);
  SensingEnv env(c);
  Events ev;
  env.set_event_sink(&ev);
  env.set_planning_airspeed(350);
  env.Reset(b.Build());
  DispatchObservation obs;
  env.BuildDispatchObservation(&obs);
  ASSERT_TRUE(obs.PairValid(0, 0));
  env.ApplyDispatch({0, 0});
  EXPECT_EQ(env.uav_status(0), UavStatus::kAssigned);
  EXPECT_FALSE(env.TaskActive(0));
  for (int k = 0; k < 11; ++k) Step(env);  // forced home at the start of step 11, as above
  ASSERT_EQ(ev.Of(EventType::kForcedReturn).size(), 1u);
  auto dropped = ev.Of(EventType::kSensingDropped);
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_NEAR(dropped[0].t_min, kStart + 50, 1e-9);
  EXPECT_TRUE(env.TaskActive(0));  // back in the pool, still open
  EXPECT_EQ(env.task_assigned_uav(0), -1);
  EXPECT_EQ(env.metrics().sensing_done, 0);
}

TEST(Charging, ForceReturnedUavChargesToTheReadyThresholdBeforeFlyingAgain) {
  Config c = SimConfig(1, 0);
  ScenarioBuilder b(c);
  b.Order(27000, 0, 300, 1300);
  SensingEnv env(c);
  env.set_planning_airspeed(350);
  env.Reset(b.Build());
  for (int k = 0; k < 10; ++k) Step(env);
  while (env.uav_status(0) != UavStatus::kCharging) Step(env, 350);
  double battery = env.uav_battery_j(0);
  int steps_to_ready = 0;
  while (env.uav_status(0) == UavStatus::kCharging) {
    Step(env);
    ++steps_to_ready;
  }
  // 16 666.7 J/min from `battery` up to 80 % (800 kJ), in whole micro steps.
  EXPECT_EQ(steps_to_ready, static_cast<int>(std::ceil((0.8e6 - battery) / kChargeRate / 5)));
  EXPECT_EQ(env.uav_status(0), UavStatus::kIdle);
  EXPECT_GE(env.uav_battery_j(0), 0.8e6);
  // Ready, but the returned order's round trip (782.5 kJ + 200 kJ reserve) is not yet
  // affordable: it stays queued while the idle UAV keeps charging, then goes.
  EXPECT_EQ(env.pending_orders(), 1);
  int waited = 0;
  while (env.uav_status(0) == UavStatus::kIdle) {
    Step(env);
    ++waited;
  }
  EXPECT_EQ(env.uav_status(0), UavStatus::kDelivering);
  EXPECT_GE(env.uav_battery_j(0), 54000 * 14.49 + 2e5 - 1);
  EXPECT_GT(waited, 0);
}

TEST(Insertion, CheapestPositionBeforeTheFinalDepot) {
  Config c = SimConfig(1, 2);
  ScenarioBuilder b(c);
  b.Order(10000, 0, 300, 1300);
  b.Task(5000, 100, kStart, kStart + 900);    // beside the line out and back
  b.Task(10000, 3000, kStart, kStart + 900);  // beyond the destination
  SensingEnv env(c);
  env.Reset(b.Build());
  DispatchObservation obs;
  env.BuildDispatchObservation(&obs);
  ASSERT_TRUE(obs.PairValid(0, 0));
  ASSERT_TRUE(obs.PairValid(0, 1));
  // From the depot the out and back legs cost the same; ties take the earliest position.
  EXPECT_NEAR(obs.added_distance_m[0], 2 * std::hypot(5000, 100) - 10000, 1e-2);
  EXPECT_NEAR(obs.added_distance_m[1], 3000 + std::hypot(10000, 3000) - 10000, 1e-2);
  env.ApplyDispatch({0, 0});
  ASSERT_EQ(env.uav_route(0).size(), 3u);
  EXPECT_EQ(env.uav_route(0)[0].id, 0);  // before the delivery
  // Route now [task 0, destination, depot]: task 1 is cheapest between destination and depot
  // (3000 + 10 440 - 10 000) rather than between task 0 and the destination (5780 + 3000 - 5001).
  env.BuildDispatchObservation(&obs);
  ASSERT_TRUE(obs.PairValid(0, 1));
  EXPECT_NEAR(obs.added_distance_m[1], 3000 + std::hypot(10000, 3000) - 10000, 1e-2);
  env.ApplyDispatch({0, 1});
  const auto& route = env.uav_route(0);
  ASSERT_EQ(route.size(), 4u);
  EXPECT_EQ(route[0].kind, WaypointKind::kSensing);
  EXPECT_EQ(route[1].kind, WaypointKind::kDelivery);
  EXPECT_EQ(route[2].kind, WaypointKind::kSensing);
  EXPECT_EQ(route[2].id, 1);
  EXPECT_EQ(route[3].kind, WaypointKind::kDepot);
  EXPECT_EQ(env.uav_status(0), UavStatus::kDelivering);
}

TEST(Insertion, IdleUavGetsTaskThenDepotAndHoversForTheDuration) {
  Config c = SimConfig(1, 1);
  ScenarioBuilder b(c);
  b.Task(800, 0, kStart, kStart + 900).Wind({0, 60});  // 1 m/s crosswind: hover costs 4e-6*60^3
  SensingEnv env(c);
  Events ev;
  env.set_event_sink(&ev);
  env.Reset(b.Build());
  env.ApplyDispatch({0, 0});  // without building an observation first: planned on demand
  EXPECT_EQ(env.uav_status(0), UavStatus::kAssigned);
  Step(env);
  auto done = ev.Of(EventType::kSensingDone);
  ASSERT_EQ(done.size(), 1u);
  const double g = std::sqrt(500.0 * 500 - 60 * 60);
  EXPECT_NEAR(done[0].t_min, kStart + 800 / g + 1.0, 1e-9);  // arrival + 1 min hover
  EXPECT_EQ(env.metrics().sensing_done, 1);
  EXPECT_NEAR(env.metrics().phi, 0.5, 1e-12);  // one sample
  // Back by 06:04.2. Energy: two legs at g plus one minute of hover at airspeed = wind speed.
  EXPECT_EQ(env.uav_status(0), UavStatus::kIdle);
  EXPECT_NEAR(env.uav_step(0).flight_min, 2 * 800 / g + 1.0, 1e-9);
  EXPECT_NEAR(env.uav_step(0).energy_j, 2 * (800 / g) * (0.04 * g * g + kAir) + 4e-6 * 60 * 60 * 60,
              1e-6);
}

TEST(Masks, FollowStatusEnergyAndWindowRules) {
  Config c = SimConfig(3, 3);
  ScenarioBuilder b(c);
  b.Order(27000, 0, 300, 1300);  // sends UAV 0 far away (planned at 0.7 v_max)
  b.Task(1000, 0, kStart, kStart + 600);
  b.Task(2000, 0, kStart + 60, kStart + 600);  // not open yet
  b.Task(-25000, 0, kStart, kStart + 30);      // unreachable before its window closes
  SensingEnv env(c);
  env.set_planning_airspeed(350);
  env.Reset(b.Build());
  DispatchObservation obs;
  env.BuildDispatchObservation(&obs);
  EXPECT_TRUE(obs.task_mask[0]);
  EXPECT_FALSE(obs.task_mask[1]);
  EXPECT_TRUE(obs.task_mask[2]);
  for (int i = 0; i < 3; ++i) {
    EXPECT_FALSE(obs.PairValid(i, 1));
    EXPECT_FALSE(obs.PairValid(i, 2));                 // 25 km at 350 m/min takes 71 min > 30
    EXPECT_EQ(obs.pair_mask[i * 4], obs.uav_mask[i]);  // the null action goes with the UAV
  }
  EXPECT_TRUE(obs.PairValid(1, 0));
  // Fly UAV 0 at v_max until it is forced home; from then on it is never valid.
  for (int k = 0; k < 11; ++k) Step(env);
  ASSERT_EQ(env.uav_status(0), UavStatus::kLowBatteryReturn);
  env.BuildDispatchObservation(&obs);
  EXPECT_FALSE(obs.uav_mask[0]);
  for (int j = 0; j < 3; ++j) EXPECT_FALSE(obs.PairValid(0, j));
  EXPECT_THROW(env.ApplyDispatch({0, 0}), std::invalid_argument);
  while (env.uav_status(0) != UavStatus::kCharging) Step(env, 350);
  env.BuildDispatchObservation(&obs);
  EXPECT_FALSE(obs.uav_mask[0]);  // CHARGING
}

TEST(Tasks, EachTaskIsDoneAtMostOnceAndUnassignedOnesExpireAtWindowEnd) {
  Config c = SimConfig(2, 2);
  ScenarioBuilder b(c);
  b.Task(1000, 0, kStart, kStart + 600).Task(500, 500, kStart, kStart + 20);
  SensingEnv env(c);
  Events ev;
  env.set_event_sink(&ev);
  env.Reset(b.Build());
  env.ApplyDispatch({0, 0});
  EXPECT_FALSE(env.IsValidPair(1, 0));  // already assigned
  EXPECT_THROW(env.ApplyDispatch({1, 0}), std::invalid_argument);
  while (!env.done()) Step(env);
  EXPECT_EQ(ev.Of(EventType::kSensingDone).size(), 1u);
  auto expired = ev.Of(EventType::kSensingExpired);
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0].task, 1);
  EXPECT_NEAR(expired[0].t_min, kStart + 20, 1e-9);
  EXPECT_EQ(env.metrics().sensing_expired(), 1);
}

TEST(Profit, IsTheSumOfItsPartsAndTheUpperBoundHoldsIt) {
  Config c = SimConfig(2, 2);
  ScenarioBuilder b(c);
  b.Order(3000, 0, 300, 1300)
      .Order(0, 2000, 400, 1300)
      .Task(1000, 0, kStart, kStart + 600)
      .Task(-800, 300, kStart, kStart + 600);
  SensingEnv env(c);
  env.Reset(b.Build());
  env.ApplyDispatch({1, 0});
  while (!env.done()) {
    if (env.at_macro_step()) {
      DispatchObservation obs;
      env.BuildDispatchObservation(&obs);
      if (obs.PairValid(1, 1)) env.ApplyDispatch({1, 1});
    }
    Step(env);
  }
  const EpisodeMetrics& m = env.metrics();
  EXPECT_EQ(m.orders_done, 2);
  EXPECT_EQ(m.sensing_done, 2);
  EXPECT_DOUBLE_EQ(m.sensing_profit, 2000 * m.phi);
  EXPECT_DOUBLE_EQ(m.delivery_profit, 200 * 2);
  EXPECT_DOUBLE_EQ(m.energy_cost, 1e-5 * m.energy_j);
  EXPECT_DOUBLE_EQ(m.profit, m.sensing_profit + m.delivery_profit - m.energy_cost);
  EXPECT_LE(m.profit, m.upper_bound);
  EXPECT_DOUBLE_EQ(m.upper_bound, 200 * 2 + 2000 * env.coverage().PhiMax(2));
}

}  // namespace
}  // namespace tsrl

namespace tsrl {
namespace {

// docs/model.md §12.1: one UAV flies 2500 m toward an order (calm, v_max) during one macro interval
// of one micro step; another order's deadline passes in the queue.
TEST(MacroReward, IsProfitChangePlusTimeoutPlusShaping) {
  Config c = testing::SimConfig(1, 0, {"sim.K=1"});
  testing::ScenarioBuilder b(c);
  b.Order(6000, 0, 300, 1300).Order(1000, 0, 300, testing::kStart + 3);
  SensingEnv env(c);
  env.Reset(b.Build());
  MacroRewardMeter meter(c, 2e-4);
  meter.Begin(env);
  std::vector<double> a(1, 500);
  env.MicroStep(a);
  MacroRewardParts r = meter.End(env);
  // No delivery yet: dJ is the energy cost, 5 min at 10 500 J/min.
  EXPECT_NEAR(r.profit, -1e-5 * 5 * 10500, 1e-9);
  EXPECT_DOUBLE_EQ(r.timeout, -200);        // the queued order's deadline (06:03) passed
  EXPECT_NEAR(r.shape, 2e-4 * 2500, 1e-9);  // 6000 m to the target before, 3500 after
  EXPECT_NEAR(r.total(), r.profit + r.timeout + r.shape, 1e-12);
  MacroRewardMeter no_shaping(c, 0.0);  // w/o SR
  no_shaping.Begin(env);
  env.MicroStep(a);
  EXPECT_EQ(no_shaping.End(env).shape, 0);
}

}  // namespace
}  // namespace tsrl
