#pragma once
// The observation encoders (docs/model.md §13): pure functions from the state they are given to
// the named columns of feature_columns.h, so they are tested without a simulator.

#include "core/config/config.h"
#include "core/sim/feature_columns.h"
#include "core/sim/route_plan.h"
#include "core/sim/scenario.h"
#include "core/sim/types.h"

namespace tsrl {

// The constants the encoders scale by, from the config.
struct FeatureScales {
  double inv_half_size = 1;  // 1 / half the larger side of the bbox (1/m)
  double start_min = 0, episode_min = 1;
  double capacity_j = 1, reserve_j = 0, v_max_mpm = 1, micro_step_min = 1;
  int fleet = 1, tasks = 0;
  static FeatureScales FromConfig(const Config& config);
};

// The slack scale of every deadline column (minutes).
inline constexpr double kDeadlineSlackScaleMin = 480.0;
// The scale of the queued-sensing column (waypoints).
inline constexpr double kQueuedSensingScale = 5.0;
// The clip of the waypoint-steps column (micro steps).
inline constexpr double kWaypointStepsClip = 4.0;

void EncodeTaskRow(const FeatureScales& s, const SensingTask& task, double now,
                   double coverage_gain, float* row);
// `carried` is the order the UAV carries, or nullptr; `plan` its costed route.
void EncodeUavRow(const FeatureScales& s, const UavState& uav, const RoutePlan& plan,
                  const SimOrder* carried, double now, float* row);

struct GlobalInputs {
  double now = 0;
  Vec2 wind_mpm;
  int pending_orders = 0, active_tasks = 0, busy_uavs = 0;
  double battery_fraction_sum = 0;
  double phi = 0, phi_max = 0;
};
void EncodeGlobal(const FeatureScales& s, const GlobalInputs& in, float* row);

struct SpeedRowInputs {
  double now = 0;
  Vec2 wind_mpm;
  const SimOrder* carried = nullptr;
  double return_energy_j = 0;  // direct return at the planning airspeed
  double route_margin_j = 0;   // RoutePlanner::PlannedMarginJ
  double margin_at_max_j = 0;  // RoutePlanner::MarginAtMaxJ
  float pending_per_uav = 0, idle_fraction = 0;
};
// For a UAV with a non-empty route.
void EncodeSpeedRow(const FeatureScales& s, const UavState& uav, const SpeedRowInputs& in,
                    float* row);

}  // namespace tsrl
