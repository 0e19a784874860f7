#pragma once
// The PPO update (docs/methods.md §12), independent of the policy: the policy supplies
// log-probabilities, entropies and values for any set of rollout rows.
//
// Old log-probabilities and values are recomputed with libtorch at the start of the update,
// minibatch by minibatch in the first epoch's order, so the importance ratio of the first
// minibatch is exactly 1 even though rollouts are collected with the faster torch-free forward.

#include <torch/torch.h>

#include <functional>
#include <limits>
#include <string_view>
#include <vector>

#include "core/config/config.h"
#include "core/util/rng.h"
#include "learn/flat_adam.h"

namespace tsrl {

class PhaseClock;

struct PolicyEval {
  torch::Tensor logp, entropy, value;  // [rows]
  // A learner's own auxiliary loss on these rows (DyPS's reward prediction), added to PPO's;
  // undefined for most.
  torch::Tensor aux_loss;
};
// Evaluates the stored actions of rollout rows `index` (int64 [rows]) with the current weights.
using EvaluateFn = std::function<PolicyEval(const torch::Tensor& index)>;
// Fills advantages and returns from the old values of all rows (GAE, with bootstraps).
using AdvantageFn = std::function<void(
    const std::vector<float>& values, std::vector<float>* advantages, std::vector<float>* returns)>;

struct PpoStats {
  double policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clipfrac = 0,
         explained_var = 0;
  double first_ratio_max_deviation = 0;  // max |ratio - 1| on the first minibatch (0 by design)
  double lr = 0;
  int gradient_steps = 0;
  // The diagnostics PPO users expect (docs/formats.md §8.3): the gradient's norm before clipping
  // (mean over the steps), the raw advantages before their per-minibatch normalisation, and the
  // returns and old values the critic is fitted to.
  double grad_norm = 0;
  double adv_mean = 0, adv_std = 0, return_mean = 0, return_std = 0, value_mean = 0, value_std = 0;
  // With ppo.measure_snr: the cosine between the policy-loss gradients of two random halves of
  // the rollout at the update's start (near 1: the advantages agree on a direction; near 0:
  // noise); NaN when not measured.
  double grad_cosine = std::numeric_limits<double>::quiet_NaN();
};

class Ppo {
 public:
  Ppo(const PpoConfig& config, std::vector<torch::Tensor> parameters, uint64_t seed);

  // One update over rows 0..n-1. `progress` in [0, 1] anneals the learning rate when enabled.
  PpoStats Update(int n, const EvaluateFn& evaluate, const AdvantageFn& advantages,
                  double progress);

  // Where Update's time goes, as "update: <part>" phases of `clock` (none when null).
  void set_phase_clock(PhaseClock* clock) { clock_ = clock; }

  FlatAdam& optimizer() { return optimizer_; }
  Rng& shuffle_rng() { return rng_; }
  const PpoConfig& config() const { return config_; }

 private:
  std::vector<std::vector<int64_t>> Minibatches(int n);
  // The flat policy-loss gradient of rows `index` with their advantages normalised among them.
  torch::Tensor PolicyGradient(const torch::Tensor& index, const EvaluateFn& evaluate,
                               const torch::Tensor& adv_all, const torch::Tensor& old_logp_all);
  void Mark(std::string_view part);

  PpoConfig config_;
  PhaseClock* clock_ = nullptr;
  std::vector<torch::Tensor> parameters_;
  FlatAdam optimizer_;
  Rng rng_;
};

// Orthogonal initialisation of a linear layer (weight gain `gain`, bias 0).
void OrthogonalInit(torch::nn::Linear& layer, double gain);

}  // namespace tsrl
