#pragma once
// DECO (Lu et al. 2024; docs/methods.md §5a) as a dispatcher, torch-free. DECO is a hierarchical
// actor-critic for delivery couriers: at each encounter event a selector decides whether to
// transfer orders at all, and a scheduler gives each candidate order to one of the couriers
// involved, under a time-constrained order mask. In our world an event is a UAV that may take a
// sensing task at a decision epoch: every valid UAV, in index order, is one event of the macro
// step (several decisions per macro step):
//   selector   [hold, assign] = Trunk_s([u_i ; g ; s_i ; r_i])           2-way softmax
//   scheduler  logit_ij       = Trunk_c([u_i ; z_j ; g ; cost_ij])       over the tasks UAV i
//              may take (the pair mask is DECO's time-constrained mask: battery and deadlines)
//   Trunk(x)   = 512 -> 256 -> 128 -> 64 (Linear, LayerNorm, ReLU) -> 32 (Linear, ReLU) -> head
// with u, z, g the normalised UAV, task and global rows, s_i = (cheapest insertion cost / 10 km,
// share of tasks UAV i may take), r_i = s_i's cost minus the least one over the valid UAVs (the
// event seen against the others, as DECO's selector sees both couriers of an encounter) and
// cost_ij the pair's added distance / 10 km. The original's
// trunk lifts each scalar feature to a 32-wide token for a 4-head attention and then applies
// constant all-ones 1x1 convolutions with BatchNorm; ours is trainable with LayerNorm, so the
// policy that acts in the rollouts is the one PPO scores (docs/deviations.md, DECO).
// learn/deco_net.h is the libtorch twin that trains it.

#include <memory>
#include <vector>

#include "core/infer/dense.h"
#include "core/infer/dispatch_policy.h"
#include "core/infer/normalizer.h"
#include "core/infer/uav_events.h"

namespace tsrl {

class WeightFile;

class DecoModel : public DispatchPolicy {
 public:
  static DecoModel FromWeights(const WeightFile& weights);

  std::unique_ptr<DispatchPolicy> Clone() const override {
    return std::make_unique<DecoModel>(*this);
  }
  MacroAction Decide(const DispatchObservation& obs, bool greedy, Rng* rng) override;
  double LogProb(const DispatchObservation& obs, MacroAction a) override;
  bool WantsAnother() const override { return events_.More(); }
  // The event's UAV takes the teacher's task when it is the teacher's UAV, and holds otherwise:
  // SFG's decisions, asked again after each assignment, in DECO's event order.
  MacroAction Imitate(const DispatchObservation& obs, MacroAction teacher) override;

  // The selector's P(assign) and the scheduler's distribution over keys (null first, always 0)
  // of UAV `uav`, for tests.
  double AssignProbability(const DispatchObservation& obs, int uav);
  std::vector<double> TaskProbabilities(const DispatchObservation& obs, int uav);

 private:
  void SelectorLogits(const DispatchObservation& obs, int uav, float out[2]);
  // Keys 0..M of `uav` into logits_: key 0 masked, tasks masked by the pair mask.
  void SchedulerLogits(const DispatchObservation& obs, int uav);

  ObservationNormalizers norm_;
  NormalizedRows rows_;  // the last observation, normalised
  Mlp selector_, scheduler_;
  UavEvents events_;
  // Scratch: head inputs and logits.
  std::vector<float> in_, logits_;
};

}  // namespace tsrl
