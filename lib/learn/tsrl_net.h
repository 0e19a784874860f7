#pragma once
// The TSRL dispatcher network in libtorch, for training (see core/infer/tsrl_model.h for
// the architecture; the two are tested to agree). Inputs are batches of normalised
// observations; padding to the environment's fixed sizes comes from the observation itself.

#include <torch/torch.h>

#include "core/infer/tsrl_model.h"
#include "core/infer/weights.h"
#include "learn/dispatch_learner.h"
#include "learn/ppo.h"

namespace tsrl {

class RunningMeanStd;

struct TsrlHeads {
  torch::Tensor uav_logits;   // [B, N] masked (factorised), or
  torch::Tensor pair_logits;  // [B, N * (M + 1)] masked (single-stage)
  torch::Tensor value;        // [B]
};

struct TsrlNetImpl : torch::nn::Module {
  explicit TsrlNetImpl(const TsrlModelInfo& info);

  // Encoders, attention and pooling; returns f_u [B, N, E], keys [B, M + 1, E], p_z [B, E].
  std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> Encode(const DispatchBatch& b);
  // Task-head logits of the given UAV of each batch row: [B, M + 1], masked.
  torch::Tensor TaskLogits(const DispatchBatch& b, const torch::Tensor& f_u,
                           const torch::Tensor& keys, const torch::Tensor& p_z,
                           const torch::Tensor& uav);
  torch::Tensor Value(const DispatchBatch& b, const torch::Tensor& f_u, const torch::Tensor& p_z);

  // Log-prob, entropy and value of actions (uav [B], key [B], key 0 = null). The factorised
  // entropy is H(pi_u) + H(pi_z | the taken UAV), a one-sample estimate of the joint entropy
  // that scores one task row per state instead of N.
  PolicyEval Evaluate(const DispatchBatch& b, const torch::Tensor& uav, const torch::Tensor& key);
  torch::Tensor Values(const DispatchBatch& b);

  TsrlModelInfo info;
  torch::nn::Linear uav_enc0{nullptr}, uav_enc1{nullptr}, task_enc0{nullptr}, task_enc1{nullptr};
  torch::nn::Linear attn_q{nullptr}, attn_k{nullptr}, attn_v{nullptr}, attn_o{nullptr},
      fuse{nullptr};
  torch::nn::Linear uav_head0{nullptr}, uav_head1{nullptr}, task_head0{nullptr},
      task_head1{nullptr};
  torch::nn::Linear critic0{nullptr}, critic1{nullptr};
  torch::Tensor null_key;
  torch::Tensor attn_cost;  // [heads]: weight of the pair's insertion cost in the attention scores
};
TORCH_MODULE(TsrlNet);

// Writes the network's weights in the layout TsrlModel::FromWeights reads (without the
// normalisers; ExportTsrlNet adds them).
void ExportTsrlNetWeights(TsrlNet& net, WeightFile* out);
// The network and the three normalisers: a complete policy.bin.
void ExportTsrlNet(TsrlNet& net, const RunningMeanStd& norm_uav, const RunningMeanStd& norm_task,
                   const RunningMeanStd& norm_global, WeightFile* out);

// TSRL's network (and w/o SD's, `variant`) as a learner, widths from high.*.
std::unique_ptr<DispatchLearner> MakeTsrlLearner(const Config& config, TsrlVariant variant);

}  // namespace tsrl
