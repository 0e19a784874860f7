#include "core/sim/reward.h"

#include <algorithm>

namespace tsrl {

void MacroRewardMeter::Begin(const SensingEnv& env) {
  profit_ = env.profit();
  timeouts_ = env.metrics().orders_timed_out;
  distance_ = env.TotalTargetDistance();
}

MacroRewardParts MacroRewardMeter::End(const SensingEnv& env) const {
  MacroRewardParts r;
  r.profit = env.profit() - profit_;
  r.timeout = -timeout_penalty_ * (env.metrics().orders_timed_out - timeouts_);
  r.shape = lambda_shape_ * (distance_ - env.TotalTargetDistance());
  return r;
}

MicroPrices MicroPrices::FromConfig(const Config& c) {
  MicroPrices p;
  p.w = c.low.reward;
  p.w_o = c.objective.w_o;
  p.w_e = c.objective.w_e;
  p.w_z = c.objective.w_z;
  p.minute_value = c.low.reward.minute_value.value_or(0);
  p.charge_j_per_min = c.uav.charge_kw * 1000 * 60;
  p.episode_end_min = c.episode.end_min;
  return p;
}

double MicroReward(const MicroPrices& p, const SensingEnv& env, int i, const BeforeStep& before,
                   double t0, double end_of_carry) {
  const UavStepStats& s = env.uav_step(i);
  const bool stranded_now = env.uav_stranded(i) && !before.stranded;
  if (p.w.profile == LowRewardProfile::kProfit) {
    // J's own prices, and the UAV-minutes it uses: away now, and charging later for its energy.
    double r = p.w_o * s.delivered + p.w_z * s.coverage_gain - p.w_e * s.energy_j -
               p.minute_value * (s.flight_min + s.energy_j / p.charge_j_per_min);
    if (stranded_now) r -= p.minute_value * std::max(0.0, p.episode_end_min - env.now());
    return r;
  }
  const LowRewardConfig& w = p.w;
  double r = w.progress_per_km * s.distance_m / 1000 - w.energy_per_kj * s.energy_j / 1000 -
             (w.time_per_min + w.queue_time_per_min * before.queue) * s.flight_min;
  if (before.deadline >= 0) {
    double t1 = env.now();
    double until = end_of_carry >= 0 ? end_of_carry : t1;
    double late = std::max(0.0, until - std::max(t0, before.deadline));
    r -= w.late_per_min * late;
  }
  r += w.delivery_bonus * s.delivered + w.sensing_bonus * s.sensed;
  if (env.uav_route(i).empty()) r += w.landing_bonus;
  if (s.forced_return) r -= w.forced_return_penalty;
  if (stranded_now) r -= w.stranded_penalty;
  if (!env.uav_route(i).empty())
    r -= w.deficit_per_kj * std::max(0.0, -env.PlannedMarginJ(i)) / 1000;
  return r;
}

}  // namespace tsrl
