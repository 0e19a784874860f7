#pragma once
// The training rewards (docs/model.md §12); training signals only, evaluation reports J.
//
// The dispatcher's macro reward (docs/model.md §12.1) over the micro steps after a decision:
//   r = dJ + r_timeout + r_shape,
//   r_timeout = -reward.timeout_penalty per order whose deadline passed undelivered,
//   r_shape   = lambda_shape * sum_i (d_i,t - d_i,t+1), d = distance to the UAV's current target.
// The shaping term is potential-based (potential -lambda * sum d).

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

// The velocity controller's micro reward of one UAV for one micro step (docs/model.md §12.2;
// the profiles in config.h, LowRewardConfig).

// What the micro reward needs to know about a UAV from before the step.
struct BeforeStep {
  double deadline = -1;  // of the carried order, -1 when not carrying
  bool stranded = false;
  double queue = 0;  // pending orders per UAV of the fleet
};

// The prices, resolved once per run.
struct MicroPrices {
  LowRewardConfig w;
  double w_o = 0, w_e = 0, w_z = 0;  // J's prices
  double minute_value = 0;           // cents per UAV-minute (profit profile)
  double charge_j_per_min = 1;       // the depot's charging rate
  double episode_end_min = 0;
  // From the config; minute_value as given (or 0 when it is to be measured).
  static MicroPrices FromConfig(const Config& config);
};

// `t0` is the step's start; `end_of_carry` the time the carried order was delivered or brought
// back in the step, or -1.
double MicroReward(const MicroPrices& prices, const SensingEnv& env, int uav,
                   const BeforeStep& before, double t0, double end_of_carry);

}  // namespace tsrl
