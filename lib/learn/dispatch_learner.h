#pragma once
// What a learned dispatcher's network implements to be trained by the one Stage II trainer
// (learn/train_high.h; docs/extending.md §4). The trainer stores observations and (UAV, key)
// decisions (key 0 = null or HOLD, j + 1 = task j; see core/infer/dispatch_policy.h), and asks
// the learner to score them; the learner exports its weights for its torch-free policy, which
// is what the rollouts sample from and what `eval` plays.

#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/infer/normalizer.h"
#include "core/sim/observation.h"
#include "learn/ppo.h"

namespace tsrl {

class WeightFile;

// A batch of macro observations (already normalised), as tensors.
struct DispatchBatch {
  torch::Tensor uav;        // [B, N, F_u]
  torch::Tensor task;       // [B, M, F_z]
  torch::Tensor global;     // [B, F_g]
  torch::Tensor uav_mask;   // [B, N] bool
  torch::Tensor task_mask;  // [B, M] bool
  torch::Tensor pair_mask;  // [B, N, M + 1] bool, column 0 = null
  torch::Tensor pair_cost;  // [B, N, M] added distance / kPairCostScaleM
  torch::Tensor raw_gain;   // [B, M] the tasks' coverage gain, not normalised (SMORE's prior)
  torch::Tensor context;    // [B, C] the policy's row context (DispatchPolicy::RowContext), C >= 0
};

// The rows `index` of a batch.
DispatchBatch SelectRows(const DispatchBatch& b, const torch::Tensor& index);

// A UAV's options as UavTaskSummary (core/infer/pair_features.h) computes them: [B, N, 2].
torch::Tensor UavTaskSummary(const DispatchBatch& b);

// Observations stored for training: normalised features, masks and pair costs of many states.
struct ObservationStore {
  int n = 0, m = 0;
  int context_width = 0;
  std::vector<float> uav, task, global, pair_cost, raw_gain, context;
  std::vector<uint8_t> uav_mask, task_mask, pair_mask;
  int size() const {
    return static_cast<int>(global.size() / DispatchObservation::kGlobalFeatures);
  }
  void Clear();
  // Appends `obs`, normalised with the given statistics, and its row context (every row of a
  // store has the same width).
  void Add(const DispatchObservation& obs, const RunningMeanStd& norm_uav,
           const RunningMeanStd& norm_task, const RunningMeanStd& norm_global,
           const std::vector<float>& row_context = {});
  // Views of the stored rows (valid while the store is unchanged).
  DispatchBatch Tensors();
};

class DispatchLearner {
 public:
  virtual ~DispatchLearner() = default;
  // The trainable parameters and buffers (optimiser, checkpoints).
  virtual torch::nn::Module& module() = 0;
  // Log-probability, entropy and value of the stored decisions (uav [B], key [B]).
  virtual PolicyEval Evaluate(const DispatchBatch& batch, const torch::Tensor& uav,
                              const torch::Tensor& key) = 0;
  virtual torch::Tensor Values(const DispatchBatch& batch) = 0;
  // Writes the network in the layout its policy loader (core/policy/learned_methods.h) reads;
  // the trainer adds the observation normalisers.
  virtual void ExportWeights(WeightFile* out) = 0;
  // The widths the loader needs, recorded under model.yaml's `architecture`.
  virtual std::map<std::string, int> Architecture() const = 0;
};

// Writes the three observation normalisers the policies read ("norm_uav", "norm_task",
// "norm_global").
void ExportNormalizers(const RunningMeanStd& norm_uav, const RunningMeanStd& norm_task,
                       const RunningMeanStd& norm_global, WeightFile* out);

}  // namespace tsrl
