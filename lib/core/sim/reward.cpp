#include "core/sim/reward.h"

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

}  // namespace tsrl
