#pragma once
// D2SN (Yue et al., CIKM 2024; docs/methods.md §5b) as a dispatcher, torch-free. An
// encoder-decoder that scores every UAV x task pair at once and decides when to stop assigning:
//   h_u = T_u(L_u([u_i ; g]))   two transformer layers over the UAVs
//   h_z = T_z(L_z([z_j ; g]))   two transformer layers over the active tasks
//   h_u' = LN(h_u + MHA(h_u, h_z)),  h_z' = LN(h_z + MHA(h_z, h_u))   cross-attention both ways
//   l_ij = 10 tanh((W_q h_u'_i) . (W_k h_z'_j) / sqrt(E) + c cost_ij)   N x M pair scores
//   l_hold = MLP([mean h_u' ; mean over active tasks h_z' ; g])       one HOLD logit
// one softmax over the valid pairs and HOLD; after an assignment the observation is rebuilt
// and D2SN decides again, until it holds (an inner episode per macro step). HOLD is encoded as
// the null action of the first valid UAV. Both sets are permutation-equivariant and any size
// works ("double scalable"), and its cost grows with fleet x tasks. learn/d2sn_net.h trains it.

#include <memory>
#include <vector>

#include "core/infer/attention.h"
#include "core/infer/dense.h"
#include "core/infer/dispatch_policy.h"
#include "core/infer/normalizer.h"

namespace tsrl {

class WeightFile;

struct D2snInfo {
  int embed = 64, heads = 4, layers = 2;
};

class D2snModel : public DispatchPolicy {
 public:
  static D2snModel FromWeights(const WeightFile& weights, const D2snInfo& info);

  std::unique_ptr<DispatchPolicy> Clone() const override {
    return std::make_unique<D2snModel>(*this);
  }
  MacroAction Decide(const DispatchObservation& obs, bool greedy, Rng* rng) override;
  double LogProb(const DispatchObservation& obs, MacroAction a) override;
  bool WantsAnother() const override { return !held_; }
  // SFG's decision as the first of the macro step, then HOLD.
  MacroAction Imitate(const DispatchObservation& obs, MacroAction teacher) override;

 private:
  // logits_ over N x M pairs then HOLD (masked entries kMaskedLogitF).
  void Logits(const DispatchObservation& obs);
  static MacroAction Hold(const DispatchObservation& obs);

  D2snInfo info_;
  ObservationNormalizers norm_;
  SetEncoder uavs_, tasks_;
  Mlp pair_q_, pair_k_, hold_;
  MultiHeadAttention cross_uz_, cross_zu_;
  std::vector<float> cross_u_gamma_, cross_u_beta_, cross_z_gamma_, cross_z_beta_;
  float cost_weight_ = 0;
  bool held_ = false;
  std::vector<float> g_, h_u_, h_z_, pooled_, zbar_, q_, k_, logits_;
};

}  // namespace tsrl
