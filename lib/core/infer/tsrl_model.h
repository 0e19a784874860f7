#pragma once
// The TSRL sensing dispatcher (docs/methods.md §5) over exported weights, torch-free: what `eval
// --model` and the Stage II rollouts run. learn/tsrl_net.h is the same network in libtorch for
// training; the two are tested to agree.
//
// Per macro state, with the observation normalised (frozen statistics) and g the global vector:
//   h_u  = UavEnc([uav_i ; g])                  N x E   (MLP: F_u+F_g -> hidden -> E)
//   h_z  = TaskEnc([task_j ; g])                M x E
//   keys = [null ; h_z]                         key 0 is the null action, always valid
//   c_i  = MultiHeadAttention(q = h_u_i, keys)  over the keys UAV i may take (pair mask), each
//          score biased by a learned per-head weight times the pair's insertion cost
//   f_u  = ReLU(Fuse([h_u ; Wo c]))             the UAV's task-aware embedding
//   p_z  = mean of h_z over active tasks        permutation-invariant task summary
//   UAV head   logit_i  = MLP([f_u_i ; p_z ; g ; s_i])              masked by the UAV mask,
//              s_i = (cheapest insertion cost of UAV i / 10 km, fraction of tasks it may take)
//   task head  logit_ik = MLP([f_u_i ; keys_k ; p_z ; cost_ik])     masked by the pair mask,
//              cost_ik = added distance of the cheapest insertion / 10 km (0 for null)
//   critic     V        = MLP([mean f_u ; p_z ; g])
// TSRL samples i from the UAV head, then k from the task head of UAV i, so only one UAV's task
// row is scored: pi(i, k) = pi_u(i) pi_z(k | i). The single-stage variant (w/o SD) scores every
// (i, k) pair with the task head and takes one softmax over all of them.

#include <string>
#include <vector>

#include "core/infer/dense.h"
#include "core/infer/dispatch_policy.h"
#include "core/infer/normalizer.h"
#include "core/infer/pair_features.h"
#include "core/sim/observation.h"
#include "core/sim/types.h"
#include "core/util/rng.h"

namespace tsrl {

class WeightFile;

enum class TsrlVariant { kFactorised, kSingleStage };

struct TsrlModelInfo {
  TsrlVariant variant = TsrlVariant::kFactorised;
  int embed = 128, hidden = 256, head_hidden = 128, heads = 4;
};

class TsrlModel : public DispatchPolicy {
 public:
  static TsrlModel FromWeights(const WeightFile& weights, const TsrlModelInfo& info);

  const TsrlModelInfo& info() const { return info_; }

  // One decision. Greedy takes the argmax of each head; otherwise samples with `rng`.
  // obs.any_valid must hold.
  MacroAction Decide(const DispatchObservation& obs, bool greedy, Rng* rng) override;
  double LogProb(const DispatchObservation& obs, MacroAction a) override;
  std::unique_ptr<DispatchPolicy> Clone() const override {
    return std::make_unique<TsrlModel>(*this);
  }

  // Probabilities, for tests: the UAV head's distribution (factorised) or, for the single-stage
  // variant, the joint distribution over N x (M + 1) pairs; and the task head's distribution
  // for UAV `uav` (factorised only).
  std::vector<double> UavProbabilities(const DispatchObservation& obs);
  std::vector<double> TaskProbabilities(const DispatchObservation& obs, int uav);
  std::vector<double> PairProbabilities(const DispatchObservation& obs);
  double Value(const DispatchObservation& obs);

 private:
  // Encodes the tasks and the UAVs in `uavs_` (all UAVs, or only the valid ones: no UAV's
  // logits depend on another UAV's row, so decisions skip the UAVs the masks rule out).
  void Encode(const DispatchObservation& obs, bool all_uavs);
  // Task-head logits of UAV i (an encoded one) over its keys (null first), masked with -1e9.
  void TaskLogits(const DispatchObservation& obs, int i, float* out);
  // UAV-head logits into logits_ (masked).
  void UavLogits(const DispatchObservation& obs);

  TsrlModelInfo info_;
  ObservationNormalizers norm_;
  Mlp uav_enc_, task_enc_, attn_q_, attn_k_, attn_v_, attn_o_, fuse_, uav_head_, task_head_,
      critic_;
  std::vector<float> null_key_, attn_cost_;

  // Scratch, sized on first use (one model per worker thread).
  int n_ = 0, m_ = 0;
  std::vector<int> uavs_, slot_;  // encoded UAVs, and each UAV's row among them (-1: skipped)
  std::vector<float> in_, h_u_, keys_, q_, k_, v_, ctx_, cat_, f_u_, p_z_, g_n_, logits_, head_in_,
      scores_;
};

}  // namespace tsrl
