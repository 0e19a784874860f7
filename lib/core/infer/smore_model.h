#pragma once
// SMORE (Wang et al., ICDE 2024; docs/methods.md §5c) as a dispatcher, torch-free: transformer
// encoders for the tasks and the UAVs, then a UAV pointer and a task pointer (TASNet), picking
// UAV then task repeatedly inside a macro step until nothing is feasible:
//   h_z = T_z(L_z([z_j ; g])), zbar = mean over active tasks;  h_u = T_u(L_u([u_i ; g]))
//   c   = mean_i C(h_u_i)
//   UAV pointer   l_i = 10 tanh(MHA_up([c ; g] -> h_u) . K_up h_u_i / sqrt(E))   valid UAVs
//   task pointer  d_j = (cost_wj, gain_j),  k_j = [h_z_j ; d_j]
//                 l_j = 10 tanh(MHA_low([zbar ; h_u_w ; c] -> k) . K_low k_j / sqrt(E))
//                 + log prior_j,  prior_j = exp(-0.5 / (1e-3 + s_j^2))
//   with s_j = min(5, gain_j / (cost_wj + 1e-3)) min-max normalised over the UAV's feasible tasks
//   (all 1 when they span < 1e-5): SMORE's value/cost heuristic. No null action: SMORE assigns
//   while any pair is feasible. learn/smore_net.h trains it.

#include <memory>
#include <vector>

#include "core/infer/attention.h"
#include "core/infer/dense.h"
#include "core/infer/dispatch_policy.h"
#include "core/infer/normalizer.h"

namespace tsrl {

class WeightFile;

struct SmoreInfo {
  int embed = 64, heads = 4, layers = 2;
};

// SMORE's heuristic prior: log prior of each of the m tasks (masked ones left at 0) from their
// gains and costs (pair cost units), over the tasks with valid[j].
void SmoreLogPrior(const float* gain, const float* cost, const uint8_t* valid, int m,
                   float* log_prior);

class SmoreModel : public DispatchPolicy {
 public:
  static SmoreModel FromWeights(const WeightFile& weights, const SmoreInfo& info);

  std::unique_ptr<DispatchPolicy> Clone() const override {
    return std::make_unique<SmoreModel>(*this);
  }
  MacroAction Decide(const DispatchObservation& obs, bool greedy, Rng* rng) override;
  double LogProb(const DispatchObservation& obs, MacroAction a) override;
  bool WantsAnother() const override { return true; }
  // SFG's decisions, asked again after each assignment.
  MacroAction Imitate(const DispatchObservation& obs, MacroAction teacher) override;

 private:
  void Encode(const DispatchObservation& obs);
  void UavLogits(const DispatchObservation& obs);            // into logits_ [N]
  void TaskLogits(const DispatchObservation& obs, int uav);  // into logits_ [M]

  SmoreInfo info_;
  ObservationNormalizers norm_;
  SetEncoder uavs_, tasks_;
  Mlp context_, up_key_, low_key_;
  MultiHeadAttention up_attn_, low_attn_;
  std::vector<float> in_, g_, h_u_, h_z_, c_, zbar_, glimpse_, kv_, logits_, prior_, gain_, cost_;
  std::vector<uint8_t> valid_;
};

}  // namespace tsrl
