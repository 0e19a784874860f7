#pragma once
// The dispatcher's macro reward (docs/model.md §12.1) over the micro steps after a decision:
//   r = dJ + r_timeout + r_shape,
//   r_timeout = -reward.timeout_penalty per order whose deadline passed undelivered,
//   r_shape   = lambda_shape * sum_i (d_i,t - d_i,t+1), d = distance to the UAV's current target.
// The shaping term is potential-based (potential -lambda * sum d). Training signals only:
// evaluation reports J.

#include "core/config/config.h"
#include "core/sim/env.h"

namespace tsrl {

struct MacroRewardParts {
  double profit = 0, timeout = 0, shape = 0;
  double total() const { return profit + timeout + shape; }
};

class MacroRewardMeter {
 public:
  // lambda_shape is reward.lambda_shape, or 0 for the w/o SR ablation.
  MacroRewardMeter(const Config& config, double lambda_shape)
      : timeout_penalty_(config.reward.timeout_penalty), lambda_shape_(lambda_shape) {}

  // Remembers the state at the start of the interval.
  void Begin(const SensingEnv& env);
  // The reward from Begin() to now.
  MacroRewardParts End(const SensingEnv& env) const;

 private:
  double timeout_penalty_, lambda_shape_;
  double profit_ = 0, distance_ = 0;
  int timeouts_ = 0;
};

}  // namespace tsrl
