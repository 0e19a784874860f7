#include "core/sim/features.h"

#include <algorithm>
#include <cmath>

#include "core/sim/energy.h"
#include "core/util/geo.h"

namespace tsrl {

namespace {

inline float Clip(double v, double lo, double hi) {
  return static_cast<float>(std::clamp(v, lo, hi));
}

}  // namespace

FeatureScales FeatureScales::FromConfig(const Config& c) {
  FeatureScales s;
  // Region half-size: half the larger side of the bbox, for scaling positions.
  Projection p(c.city.bbox.Centre());
  double x0, y0, x1, y1;
  p.ToXY({c.city.bbox.lng_min, c.city.bbox.lat_min}, &x0, &y0);
  p.ToXY({c.city.bbox.lng_max, c.city.bbox.lat_max}, &x1, &y1);
  s.inv_half_size = 1.0 / (std::max(x1 - x0, y1 - y0) / 2);
  s.start_min = c.episode.start_min;
  s.episode_min = c.episode.end_min - c.episode.start_min;
  s.capacity_j = c.uav.battery_kj * 1000;
  s.reserve_j = c.uav.reserve_fraction * s.capacity_j;
  s.v_max_mpm = KmhToMpm(c.uav.max_speed_kmh);
  s.micro_step_min = c.sim.micro_step_min;
  s.fleet = c.uav.count;
  s.tasks = c.sensing.count;
  return s;
}

void EncodeTaskRow(const FeatureScales& s, const SensingTask& t, double now, double coverage_gain,
                   float* f) {
  f[task_col::kPosX] = static_cast<float>(t.pos.x * s.inv_half_size);
  f[task_col::kPosY] = static_cast<float>(t.pos.y * s.inv_half_size);
  f[task_col::kOpensIn] = static_cast<float>((t.window_start - now) / s.episode_min);
  f[task_col::kClosesIn] = static_cast<float>((t.window_end - now) / s.episode_min);
  f[task_col::kDepotDist] = static_cast<float>(t.pos.Norm() * s.inv_half_size);
  f[task_col::kCoverageGain] = static_cast<float>(coverage_gain);
}

void EncodeUavRow(const FeatureScales& s, const UavState& u, const RoutePlan& plan,
                  const SimOrder* carried, double now, float* f) {
  f[uav_col::kPosX] = static_cast<float>(u.pos.x * s.inv_half_size);
  f[uav_col::kPosY] = static_cast<float>(u.pos.y * s.inv_half_size);
  f[uav_col::kBattery] = static_cast<float>(u.battery_j / s.capacity_j);
  for (int k = 0; k < kNumUavStatuses; ++k)
    f[uav_col::kStatusIdle + k] = static_cast<int>(u.status) == k;
  f[uav_col::kCarrying] = carried != nullptr;
  double target_dist = 0, cos_dir = 0, sin_dir = 0;
  if (!u.route.empty()) {
    Vec2 d = u.route.front().pos - u.pos;
    target_dist = d.Norm();
    if (target_dist > 0) cos_dir = d.x / target_dist, sin_dir = d.y / target_dist;
  }
  f[uav_col::kTargetDist] = static_cast<float>(target_dist * s.inv_half_size);
  f[uav_col::kTargetDirX] = static_cast<float>(cos_dir);
  f[uav_col::kTargetDirY] = static_cast<float>(sin_dir);
  f[uav_col::kDeadlineSlack] =
      carried ? Clip((carried->deadline_min - now) / kDeadlineSlackScaleMin, -1, 1) : 0.f;
  f[uav_col::kRouteLength] =
      static_cast<float>((u.route.empty() ? 0.0 : plan.total_length) * s.inv_half_size);
  int queued = 0;
  for (const auto& w : u.route) queued += w.kind == WaypointKind::kSensing;
  f[uav_col::kSensingQueued] = static_cast<float>(queued / kQueuedSensingScale);
  const double route_energy = u.route.empty() ? 0.0 : plan.chosen_energy();
  f[uav_col::kRouteMargin] = Clip((u.battery_j - s.reserve_j - route_energy) / s.capacity_j, -1, 1);
}

void EncodeGlobal(const FeatureScales& s, const GlobalInputs& in, float* g) {
  const int n = s.fleet, m = s.tasks;
  g[global_col::kDayProgress] = static_cast<float>((in.now - s.start_min) / s.episode_min);
  g[global_col::kWindU] = static_cast<float>(in.wind_mpm.x / s.v_max_mpm);
  g[global_col::kWindV] = static_cast<float>(in.wind_mpm.y / s.v_max_mpm);
  g[global_col::kPendingOrders] = static_cast<float>(double(in.pending_orders) / n);
  g[global_col::kActiveTasks] = static_cast<float>(m ? double(in.active_tasks) / m : 0.0);
  g[global_col::kMeanBattery] = static_cast<float>(in.battery_fraction_sum / n);
  g[global_col::kBusyFraction] = static_cast<float>(double(in.busy_uavs) / n);
  g[global_col::kCoverageProgress] = static_cast<float>(in.phi_max > 0 ? in.phi / in.phi_max : 0.0);
}

void EncodeSpeedRow(const FeatureScales& s, const UavState& u, const SpeedRowInputs& in, float* f) {
  const Waypoint& w = u.route.front();
  Vec2 d = w.pos - u.pos;
  double len = d.Norm(), along = 0, cross = 0;
  if (len > 0) WindComponents(in.wind_mpm, d.x / len, d.y / len, &along, &cross);
  double rest = 0;
  for (size_t k = 1; k < u.route.size(); ++k) rest += Distance(u.route[k - 1].pos, u.route[k].pos);
  f[speed_col::kWaypointDist] = static_cast<float>(len * s.inv_half_size);
  f[speed_col::kWaypointSteps] =
      Clip(len / (s.v_max_mpm * s.micro_step_min), 0, kWaypointStepsClip);
  f[speed_col::kWindAlong] = static_cast<float>(along / s.v_max_mpm);
  f[speed_col::kWindCross] = static_cast<float>(cross / s.v_max_mpm);
  f[speed_col::kBattery] = static_cast<float>(u.battery_j / s.capacity_j);
  f[speed_col::kReturnMargin] =
      Clip((u.battery_j - s.reserve_j - in.return_energy_j) / s.capacity_j, -1, 1);
  f[speed_col::kRouteMargin] = Clip(in.route_margin_j / s.capacity_j, -1, 1);
  f[speed_col::kCarrying] = in.carried != nullptr;
  f[speed_col::kDeadlineSlack] =
      in.carried ? Clip((in.carried->deadline_min - in.now) / kDeadlineSlackScaleMin, -1, 1) : 0.f;
  f[speed_col::kLegDelivery] = w.kind == WaypointKind::kDelivery;
  f[speed_col::kLegSensing] = w.kind == WaypointKind::kSensing;
  f[speed_col::kLegReturn] = w.kind == WaypointKind::kDepot;
  f[speed_col::kDayProgress] = static_cast<float>((in.now - s.start_min) / s.episode_min);
  f[speed_col::kRestRouteLength] = static_cast<float>(rest * s.inv_half_size);
  f[speed_col::kPendingOrders] = in.pending_per_uav;
  f[speed_col::kIdleFraction] = in.idle_fraction;
  f[speed_col::kMarginAtMax] = Clip(in.margin_at_max_j / s.capacity_j, -1, 1);
}

}  // namespace tsrl
