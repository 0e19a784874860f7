#pragma once
// The feasibility estimator and cheapest insertion (docs/model.md §8, §9): what a route costs in
// time and energy at the planning airspeed under the current wind, and where a sensing task fits
// into a route. One estimator serves order assignment, the sensing masks and the forced-return
// check, so every decision agrees on what a UAV can afford.
//
// The planner is stateless apart from its constants and the planning airspeed: every query takes
// the UAV state, the time and the wind it is asked about, and writes only into the caller's
// buffers. It knows nothing of the simulator (no env.h), so it is tested on its own.

#include <vector>

#include "core/config/config.h"
#include "core/sim/energy.h"
#include "core/sim/route_plan.h"
#include "core/sim/scenario.h"
#include "core/sim/types.h"

namespace tsrl {

class RoutePlanner {
 public:
  explicit RoutePlanner(const Config& config);

  // The speed controller's planning airspeed (docs/model.md §9).
  void set_planning_airspeed(double airspeed_mpm);
  double planning_airspeed_mpm() const { return plan_airspeed_; }
  double max_airspeed_mpm() const { return v_max_; }
  const EnergyModel& energy_model() const { return energy_; }
  double reserve_j() const { return reserve_j_; }
  double capacity_j() const { return capacity_j_; }

  // One leg at the planning airspeed. Into a headwind that would hold the UAV below
  // low.plan_ground_floor_fraction x v_max, the leg is planned at the airspeed that keeps that
  // ground speed (at most v_max), since the controller can fly faster where it must. Infinite
  // when the wind blocks the leg.
  LegCost PlanLeg(Vec2 delta, double length, Vec2 wind) const;
  LegCost PlanLeg(Vec2 from, Vec2 to, Vec2 wind) const;
  // One leg at v_max (the fast plan).
  LegCost FastLeg(Vec2 delta, double length, Vec2 wind) const;
  // With low.plan_speed_mode = range, a route a full battery could fly at v_max is planned at
  // v_max and only longer routes at the planning airspeed.
  bool PlansFast(double energy_at_max) const {
    return two_speed_plan_ && energy_at_max + reserve_j_ <= capacity_j_;
  }
  bool two_speed_plan() const { return two_speed_plan_; }

  // The least energy home from `from`: at the planning airspeed (the forced-return check).
  double DirectReturnEnergy(Vec2 from, Vec2 wind) const {
    return PlanLeg(from, {0, 0}, wind).energy_j;
  }
  // Energy of the delivery round trip depot -> dest -> depot under the plan it gets.
  double RoundTripEnergy(Vec2 dest, Vec2 wind) const;

  // Costs the UAV's current route (or the virtual [depot] route of an idle UAV) at time `now`.
  void PlanRoute(const UavState& uav, double now, Vec2 wind, RoutePlan* plan) const;
  // The cheapest insertion of `task` into `plan` (of `uav`); feasible when the new route fits
  // the battery above the reserve and the task is reached before its window closes.
  Insertion CheapestInsertion(const UavState& uav, const RoutePlan& plan,
                              const SensingTask& task) const;
  DepotInsertion CostDepotInsertion(const SensingTask& task, double now, Vec2 wind) const;
  // Whether an idle UAV with `battery_j` can take the round trip `ins` to `task`.
  bool DepotInsertionFeasible(const DepotInsertion& ins, const SensingTask& task,
                              double battery_j) const {
    return ins.energy + reserve_j_ <= battery_j && ins.arrival < task.window_end;
  }

  // Battery left above the reserve after flying the remaining route as planned (J); negative
  // when the UAV is behind its plan (at least -capacity, also when the wind blocks a leg). 0
  // when landed.
  double PlannedMarginJ(const UavState& uav, Vec2 wind) const;
  // The same if the rest of the route were flown at v_max.
  double MarginAtMaxJ(const UavState& uav, Vec2 wind) const;

 private:
  EnergyModel energy_;
  double v_max_, capacity_j_, reserve_j_, hover_min_, plan_ground_floor_;
  double plan_airspeed_ = 0, plan_air_power_ = 0, vmax_air_power_ = 0;
  bool range_mode_ = false, two_speed_plan_ = false;
};

}  // namespace tsrl
