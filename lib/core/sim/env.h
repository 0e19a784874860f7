#pragma once
// SensUAV: the delivery-and-sensing world of SPEC 3, at both timescales.
//
//   env.Reset(day);
//   while (!env.done()) {
//     if (env.at_macro_step()) { env.BuildDispatchObservation(&obs); if (obs.any_valid)
//                                  env.ApplyDispatch(dispatcher.Decide(obs)); }
//     env.BuildSpeedObservation(&speed_obs);  // rows = UAVs away from the depot
//     ... airspeed per UAV ...
//     env.MicroStep(airspeeds);
//   }
//
// Everything is deterministic given (config, day scenario, actions). The environment never
// allocates after construction: routes and observation buffers are sized once.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/sim/coverage.h"
#include "core/sim/energy.h"
#include "core/sim/observation.h"
#include "core/sim/scenario.h"
#include "core/sim/types.h"

namespace tsrl {

enum class EventType : uint8_t {
  kOrderAssigned,
  kOrderDelivered,
  kOrderLate,      // the deadline passed before delivery (a timeout)
  kOrderReturned,  // brought back to the depot by a forced return, queued again
  kSensingAssigned,
  kSensingDone,
  kSensingExpired,
  kSensingDropped,  // removed from a route by a forced return, back in the pool
  kForcedReturn,
  kChargeStart,
  kChargeEnd,
};
const char* EventTypeName(EventType type);

struct SimEvent {
  double t_min = 0;  // exact time, minutes after local midnight
  int uav = -1;      // -1 when no UAV is involved (e.g. an unassigned task expiring)
  EventType type = EventType::kOrderAssigned;
  int order = -1;  // index into DayScenario::orders
  int task = -1;
  Vec2 pos;  // where it happened
};

class SensingEnv;

// Receives events as they happen and the state after each micro step (traces, tests).
class EventSink {
 public:
  virtual ~EventSink() = default;
  virtual void OnEvent(const SimEvent& event) = 0;
  virtual void OnMicroStepEnd(const SensingEnv& env) {}
};

// Counters of one episode. The profit is J = w_z phi + w_o orders_done - w_e energy_j.
struct EpisodeMetrics {
  int orders_total = 0;      // released by the episode end
  int orders_done = 0;       // delivered (late ones included)
  int orders_late = 0;       // delivered after their deadline
  int orders_timed_out = 0;  // deadline passed undelivered (late or never delivered)
  int sensing_total = 0, sensing_done = 0;
  int forced_returns = 0;
  // UAVs whose battery ran out in flight (e.g. stuck against a wind stronger than their
  // airspeed): they land where they are and stay out for the rest of the day.
  int uavs_stranded = 0;
  double energy_j = 0;
  double charged_j = 0;  // energy put back into batteries at the depot
  double phi = 0;
  double sensing_profit = 0, delivery_profit = 0, energy_cost = 0, profit = 0;
  double upper_bound = 0;
  int orders_unserved() const { return orders_total - orders_done; }
  int sensing_expired() const { return sensing_total - sensing_done; }
};

// What one UAV did during the last micro step.
struct UavStepStats {
  double airspeed_mpm = 0;     // commanded
  double groundspeed_mpm = 0;  // of the last leg flown
  double flight_min = 0;       // minutes away from the depot (flying or hovering)
  double energy_j = 0;
  double distance_m = 0;  // ground distance flown
  int delivered = 0, delivered_late = 0, sensed = 0, expired = 0;
  bool forced_return = false;
};

class SensingEnv {
 public:
  explicit SensingEnv(const Config& config);

  // Starts the episode of `day` (kept by pointer: it must outlive the episode).
  void Reset(const DayScenario& day);
  // The speed controller's planning airspeed (SPEC 3.5): v_max for `max`, a fraction of it for
  // the learned controller. Used by the one feasibility estimator everywhere.
  void set_planning_airspeed(double airspeed_mpm);
  void set_event_sink(EventSink* sink) { sink_ = sink; }

  bool done() const { return step_ >= num_steps_; }
  bool at_macro_step() const { return step_ % config_.sim.K == 0; }
  int step() const { return step_; }
  int num_steps() const { return num_steps_; }
  double now() const { return now_; }
  const DayScenario& day() const { return *day_; }

  // Fills the dispatcher observation and masks for the current state.
  void BuildDispatchObservation(DispatchObservation* obs);
  // Applies (i, j): task j is inserted into UAV i's route at its cheapest position. Throws
  // std::invalid_argument for a pair the mask does not allow; (i, kNoTask) is a no-op.
  void ApplyDispatch(MacroAction action);
  // Whether the pair is valid right now (same rules as the mask).
  bool IsValidPair(int uav, int task);

  void BuildSpeedObservation(SpeedObservation* obs) const;
  // Advances one micro step. `airspeed_mpm` has one entry per UAV (clamped to [0, v_max];
  // ignored for landed UAVs).
  void MicroStep(std::span<const double> airspeed_mpm);

  const EpisodeMetrics& metrics() const { return metrics_; }
  double profit() const { return metrics_.profit; }
  // Sum over UAVs of the distance to their current target (0 when landed), for shaping.
  double TotalTargetDistance() const;

  // Read access for dispatchers, traces and tests.
  int num_uavs() const { return static_cast<int>(uavs_.size()); }
  int num_tasks() const { return static_cast<int>(tasks_.size()); }
  UavStatus uav_status(int i) const { return uavs_[i].status; }
  Vec2 uav_position(int i) const { return uavs_[i].pos; }
  double uav_battery_j(int i) const { return uavs_[i].battery_j; }
  int uav_carried_order(int i) const { return uavs_[i].carried; }
  bool uav_stranded(int i) const { return uavs_[i].stranded; }
  const std::vector<Waypoint>& uav_route(int i) const { return uavs_[i].route; }
  const UavStepStats& uav_step(int i) const { return uavs_[i].step; }
  bool task_done(int j) const { return tasks_[j].state == TaskState::kDone; }
  int task_assigned_uav(int j) const { return tasks_[j].uav; }
  bool TaskActive(int j) const;
  int pending_orders() const { return static_cast<int>(pending_.size()); }
  Vec2 wind_mpm() const;
  const CoverageGrid& coverage() const { return coverage_; }
  const EnergyModel& energy_model() const { return energy_; }
  double max_airspeed_mpm() const { return v_max_; }
  double planning_airspeed_mpm() const { return plan_airspeed_; }
  double battery_capacity_j() const { return capacity_j_; }
  double reserve_j() const { return reserve_j_; }
  const Config& config() const { return config_; }

  // The feasibility estimator (C4), one leg at a time: time and energy at the planning
  // airspeed under the current wind. Into a headwind that would hold the UAV below
  // low.plan_ground_floor_fraction x v_max, the leg is planned at the airspeed that keeps that
  // ground speed (at most v_max), since the controller can fly faster where it must.
  //
  // With low.plan_speed_mode = range (the default), a route a full battery could fly at v_max
  // is planned at v_max and only longer routes at the planning airspeed: the slower plan is for
  // trips v_max can never make, not a reason to leave under-charged on ordinary ones. The
  // forced-return check always uses the planning airspeed: the least energy that gets it home.
  LegCost PlanLeg(Vec2 from, Vec2 to) const;
  LegCost PlanLeg(Vec2 delta, double length) const;
  // One leg at v_max (the fast plan).
  LegCost FastLeg(Vec2 delta, double length) const;
  // Which plan a route with this energy at v_max gets.
  bool PlansFast(double energy_at_max) const {
    return two_speed_plan_ && energy_at_max + reserve_j_ <= capacity_j_;
  }
  double DirectReturnEnergy(Vec2 from) const;
  // Battery left above the reserve after flying UAV i's remaining route as planned (J); negative
  // when it is behind its plan (at least -capacity, also when the wind blocks a leg). 0 when
  // landed.
  double PlannedMarginJ(int uav) const;
  // The same if the rest of the route were flown at v_max.
  double MarginAtMaxJ(int uav) const;

 private:
  enum class OrderState : uint8_t { kNotReleased, kPending, kCarried, kDelivered };
  enum class TaskState : uint8_t { kOpen, kAssigned, kDone, kExpired };

  struct Uav {
    Vec2 pos;
    double battery_j = 0;
    UavStatus status = UavStatus::kIdle;
    int carried = -1;
    std::vector<Waypoint> route;
    double hover_left = 0;  // minutes of hovering left at route[0]
    bool charging = false;  // between charge_start and charge_end
    bool stranded = false;  // ran out of battery in flight
    UavStepStats step;
  };
  struct OrderInfo {
    OrderState state = OrderState::kNotReleased;
    double delivered_at = -1;
    int uav = -1;  // the UAV it was last given to
    bool timed_out = false;
  };
  struct TaskInfo {
    TaskState state = TaskState::kOpen;
    int uav = -1;
  };
  // The current route of one UAV, costed at the planning airspeed: points[0] is the UAV's
  // position, points[k] = route[k-1]; an idle UAV has the virtual route [depot].
  struct RoutePlan {
    int num_points = 0;
    int first_insert = 0;  // insertion positions start here (after a task being hovered)
    double total_length = 0;
    std::vector<Vec2> points;
    std::vector<double> leg_length;
    // Per plan (0 = planning airspeed, 1 = v_max): leg energies points[k] -> points[k+1], the
    // time of leaving points[k], the total.
    std::vector<double> leg_energy[2], depart_time[2];
    double total[2] = {0, 0};
    double hover_energy = 0;  // of one sensing stop under the current wind
    int chosen = 0;           // the plan the current route gets
  };

  void Emit(EventType type, double t, int uav, int order, int task, Vec2 pos);
  void PlanRoute(int i, RoutePlan* plan) const;
  // Cheapest insertion of task j into plan; returns the feasibility of that insertion.
  // `direct` (optional) receives the straight-line distance from the UAV to the task.
  bool EvaluateInsertion(int i, const RoutePlan& plan, int j, int* position, double* added,
                         double* direct = nullptr) const;
  void Fly(int i, double airspeed, double t0);
  void Arrive(int i, double t);
  void Land(int i, double t);
  void Charge(int i, double t, double minutes);
  void TakeOff(int i, double t);
  void CompleteSensing(int i, int task, double t);
  bool CheckForcedReturn(int i, double t);
  void RefreshFlightStatus(int i);
  // Draws power for up to `minutes`; returns the minutes the battery could pay for (less than
  // `minutes` only when it ran out, which strands the UAV at time t + returned value).
  double Draw(int i, double power, double minutes, double t);
  void Strand(int i, double t);
  void DropClosedSensingWaypoints(double t);
  void ExpireClosedTasks(double t_end);
  void FlagTimeouts(double t_end);
  void ReleaseOrders(double t);
  void AssignOrders(double t);
  double TripEnergy(int order);
  void UpdateProfit();
  void FinishEpisode();

  Config config_;
  EnergyModel energy_;
  CoverageGrid coverage_;
  const DayScenario* day_ = nullptr;
  EventSink* sink_ = nullptr;

  // Constants from the config, in simulator units.
  double dt_, start_, end_, v_max_, capacity_j_, reserve_j_, ready_j_, charge_rate_, hover_min_;
  double half_size_m_;
  int num_steps_;
  double plan_airspeed_, plan_air_power_, plan_ground_floor_, vmax_air_power_;
  bool two_speed_plan_ = false;

  int step_ = 0;
  double now_ = 0;
  std::vector<Uav> uavs_;
  std::vector<OrderInfo> orders_;
  std::vector<TaskInfo> tasks_;
  std::vector<int> pending_;      // order indices, earliest release first
  std::vector<int> by_deadline_;  // order indices sorted by deadline
  size_t next_release_ = 0, next_deadline_ = 0;
  std::vector<double> trip_energy_;  // per order, cached for one step
  std::vector<int> trip_energy_step_;
  EpisodeMetrics metrics_;

  // Every idle UAV sits at the depot with the same virtual route, so their insertions differ
  // only in the battery check: costed once per observation.
  struct DepotInsertion {
    double distance = 0, energy = 0, arrival = 0;  // under the plan the round trip gets
  };
  std::vector<DepotInsertion> depot_insertions_;

  // Insertion plans of the last observation, reused by ApplyDispatch.
  std::vector<RoutePlan> plans_;
  std::vector<int> insert_position_;  // uav x task, -1 = invalid
  uint64_t state_version_ = 0, plan_version_ = ~uint64_t{0};
};

}  // namespace tsrl
