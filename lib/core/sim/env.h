#pragma once
// SensUAV: the delivery-and-sensing world of docs/model.md, at both timescales.
//
//   env.Reset(day);
//   while (!env.done()) {
//     if (env.at_macro_step()) { env.BuildDispatchObservation(&obs); if (obs.any_valid)
//                                  env.ApplyDispatch(dispatcher.Decide(obs), &obs); }
//     env.BuildSpeedObservation(&speed_obs);  // rows = UAVs away from the depot
//     ... airspeed per UAV ...
//     env.MicroStep(airspeeds);
//   }
//
// Everything is deterministic given (config, day scenario, actions). The environment never
// allocates after construction: routes and observation buffers are sized once. This file holds
// the flight dynamics and the order/task lifecycle; route costing and insertion are the
// RoutePlanner's (route_planner.h), and the observation columns are encoded by features.h.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/sim/coverage.h"
#include "core/sim/energy.h"
#include "core/sim/features.h"
#include "core/sim/observation.h"
#include "core/sim/route_planner.h"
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
  double charged_j = 0;   // energy put back into batteries at the depot
  double flight_min = 0;  // UAV-minutes away from the depot (flying, hovering, held by wind)
  double phi = 0;
  double sensing_profit = 0, delivery_profit = 0, energy_cost = 0, profit = 0;
  double upper_bound = 0;
  int orders_unserved() const { return orders_total - orders_done; }
  int sensing_expired() const { return sensing_total - sensing_done; }
};

class SensingEnv {
 public:
  explicit SensingEnv(const Config& config);
  // Never copied whole: a copy would carry the event sink (writing into another episode's trace)
  // and the day (its future). Forks of an episode go through CopyStateFrom.
  SensingEnv(const SensingEnv&) = delete;
  SensingEnv& operator=(const SensingEnv&) = delete;

  // Starts the episode of `day` (kept by pointer: it must outlive the episode).
  void Reset(const DayScenario& day);
  // The speed controller's planning airspeed (docs/model.md §9): v_max for `max`, a fraction of
  // it for the learned controller. Used by the one feasibility estimator everywhere.
  void set_planning_airspeed(double airspeed_mpm) { planner_.set_planning_airspeed(airspeed_mpm); }
  void set_event_sink(EventSink* sink) { sink_ = sink; }

  bool done() const { return step_ >= num_steps_; }
  bool at_macro_step() const { return step_ % config_.sim.K == 0; }
  int step() const { return step_; }
  int num_steps() const { return num_steps_; }
  double now() const { return now_; }
  const DayScenario& day() const { return *day_; }

  // Fills the dispatcher observation, its masks and the insertion positions behind them
  // (obs->insert_position, stamped with the current state) for the current state.
  void BuildDispatchObservation(DispatchObservation* obs) const;
  // Applies (i, j): task j is inserted into UAV i's route at its cheapest position. When
  // `planned` is an observation of the current state, its insertion positions are reused;
  // otherwise they are recomputed. Throws std::invalid_argument for a pair the mask does not
  // allow; (i, kNoTask) is a no-op. Several calls per macro step are fine: each is checked
  // against the state the previous one left.
  void ApplyDispatch(MacroAction action, const DispatchObservation* planned = nullptr);
  // Whether the pair is valid right now (same rules as the mask). Allocates; for checks.
  bool IsValidPair(int uav, int task) const;

  // The state of a running episode, for a training checkpoint: LoadState continues the episode
  // of `day` (the same scenario SaveState's episode played) exactly where it was saved.
  void SaveState(ByteWriter* out) const;
  void LoadState(const DayScenario& day, ByteReader* in);

  // A fork (docs/methods.md §17): this environment continues `live`'s episode from where it is
  // now, on `day`, which holds what is known now (live's released orders at the same indices,
  // its tasks, its wind up to now: KnownSoFar) followed by some future, the episode's own or a
  // sampled one. Reuses this environment's buffers (no allocation once they are large enough),
  // plans at live's planning airspeed and never carries an event sink. Both environments must
  // have the same config.
  void CopyStateFrom(const SensingEnv& live, const DayScenario& day);
  // What an operator knows of the day now, the start of every fork's day: the orders released
  // so far (in release order, the indices the state uses), the sensing tasks (published for the
  // whole day) and the wind up to the current micro step. `out`'s buffers are reused.
  void KnownSoFar(DayScenario* out) const;
  // A digest of the episode's state, field by field (SaveState's bytes hold struct padding):
  // equal for equal states of the same day, whatever process computed it.
  uint64_t StateDigest() const;
  // The orders released so far (the first released_orders() of the day's).
  int released_orders() const { return static_cast<int>(next_release_); }

  // Without `features`, only the rows' UAVs (who flies), for a controller that reads nothing
  // else; the features are then left empty.
  void BuildSpeedObservation(SpeedObservation* obs, bool features = true) const;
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
  const UavState& uav(int i) const { return uavs_[i]; }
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
  const RoutePlanner& planner() const { return planner_; }
  const EnergyModel& energy_model() const { return planner_.energy_model(); }
  double max_airspeed_mpm() const { return v_max_; }
  double planning_airspeed_mpm() const { return planner_.planning_airspeed_mpm(); }
  double battery_capacity_j() const { return capacity_j_; }
  double reserve_j() const { return reserve_j_; }
  const Config& config() const { return config_; }

  // Battery left above the reserve after flying UAV i's remaining route as planned (J); negative
  // when it is behind its plan (at least -capacity, also when the wind blocks a leg). 0 when
  // landed.
  double PlannedMarginJ(int uav) const { return planner_.PlannedMarginJ(uavs_[uav], wind_mpm()); }
  // The same if the rest of the route were flown at v_max.
  double MarginAtMaxJ(int uav) const { return planner_.MarginAtMaxJ(uavs_[uav], wind_mpm()); }

 private:
  enum class OrderState : uint8_t { kNotReleased, kPending, kCarried, kDelivered };
  enum class TaskState : uint8_t { kOpen, kAssigned, kDone, kExpired };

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

  void Emit(EventType type, double t, int uav, int order, int task, Vec2 pos);
  // Masks, pair costs and insertion positions of UAV i's row (its route costed into `plan`).
  bool FillPairRow(int i, DispatchObservation* obs, RoutePlan* plan) const;
  // The cheapest feasible insertion position of task j for UAV i now, or -1.
  int InsertionPosition(int i, int j, RoutePlan* scratch) const;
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
  RoutePlanner planner_;
  FeatureScales scales_;
  CoverageGrid coverage_;
  const DayScenario* day_ = nullptr;
  EventSink* sink_ = nullptr;

  // Constants from the config, in simulator units.
  double dt_, start_, end_, v_max_, capacity_j_, reserve_j_, ready_j_, charge_rate_, hover_min_;
  int num_steps_;

  int step_ = 0;
  double now_ = 0;
  std::vector<UavState> uavs_;
  std::vector<OrderInfo> orders_;
  std::vector<TaskInfo> tasks_;
  std::vector<int> pending_;      // order indices, earliest release first
  std::vector<int> by_deadline_;  // order indices sorted by deadline
  size_t next_release_ = 0, next_deadline_ = 0;
  std::vector<double> trip_energy_;  // per order, cached for one step
  std::vector<int> trip_energy_step_;
  EpisodeMetrics metrics_;

  // Names the simulator state for the insertion positions an observation carries: a fresh,
  // process-wide unique number after every change, so an observation of another state (or of
  // another environment) is never mistaken for a current one.
  uint64_t state_version_ = 0;
  RoutePlan apply_scratch_;  // ApplyDispatch's plan when the observation is stale
};

}  // namespace tsrl
