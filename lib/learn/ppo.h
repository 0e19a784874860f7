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
#include <utility>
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
  // The anchored warm start (docs/methods.md §14): epochs run (fewer than ppo.epochs when
  // ppo.target_kl stopped the update), whether only the critic was fitted
  // (ppo.critic_warmup_updates), and the estimated KL(policy || anchor) at the update's start
  // (NaN without an anchor).
  int epochs_run = 0;
  bool critic_only = false;
  double kl_anchor = std::numeric_limits<double>::quiet_NaN();
  // max |log-probability at collection - recomputed| over the checked rows (0 up to float
  // rounding; larger means the two forwards disagree); NaN when none were checked.
  double logp_dev = std::numeric_limits<double>::quiet_NaN();
};

// Where an update stands in the run: `progress` in [0, 1] anneals the learning rate
// (ppo.anneal_lr); `update` (0 for the run's first) schedules the critic's warm-up and the
// learning rate's.
struct UpdateSchedule {
  double progress = 0;
  int update = 0;
};

// Rows whose log-probability the acting (torch-free) policy gave when it drew them: the update
// checks them against libtorch's recomputation (PpoStats::logp_dev).
using BehaviourLogProbs = std::vector<std::pair<int, float>>;

class Ppo {
 public:
  Ppo(const PpoConfig& config, std::vector<torch::Tensor> parameters, uint64_t seed);

  // One update over rows 0..n-1.
  PpoStats Update(int n, const EvaluateFn& evaluate, const AdvantageFn& advantages,
                  UpdateSchedule when, const BehaviourLogProbs* behaviour = nullptr);

  // The anchor of the warm start: the current weights, which every later update is pulled
  // towards with weight `coef` (coef x KL(policy || anchor), estimated on the rollout's rows).
  void SetAnchor(double coef);
  void RestoreAnchor(const torch::Tensor& weights, double coef);
  bool anchored() const { return anchor_.defined(); }
  const torch::Tensor& anchor() const { return anchor_; }
  // The learning rate of update `update` (0-based): ppo.lr, annealed and warmed up as
  // configured.
  double LearningRate(UpdateSchedule when) const;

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
  // A minibatch's advantages to unit scale: centred (mean 0, std 1), or with
  // ppo.center_advantages false only scaled (root mean square 1), keeping a sign every row shares.
  torch::Tensor NormalizeAdvantages(const torch::Tensor& adv) const;
  // The log-probabilities of the rows' actions under the anchor's weights.
  std::vector<float> AnchorLogProbs(const std::vector<std::vector<int64_t>>& batches, int n,
                                    const EvaluateFn& evaluate);
  // 1 where a weight moves the policy's log-probabilities, 0 where only the critic reads it
  // (the critic's warm-up fits the zeros' weights only).
  torch::Tensor CriticOnlyMask(const std::vector<std::vector<int64_t>>& batches,
                               const EvaluateFn& evaluate);

  PpoConfig config_;
  PhaseClock* clock_ = nullptr;
  std::vector<torch::Tensor> parameters_;
  FlatAdam optimizer_;
  Rng rng_;
  torch::Tensor anchor_;  // flat weights; undefined without an anchor
  double anchor_coef_ = 0;
  torch::Tensor critic_mask_;
};

// Orthogonal initialisation of a linear layer (weight gain `gain`, bias 0).
void OrthogonalInit(torch::nn::Linear& layer, double gain);

}  // namespace tsrl
