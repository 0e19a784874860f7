#pragma once
// A learned dispatcher's torch-free inference: what `eval` plays and what the Stage II rollouts
// sample from. One implementation per architecture (TSRL's DispatchModel, DECO, ...), each built
// from exported weights by its entry in core/policy/learned_methods.h; the libtorch twin that
// trains it implements learn/dispatch_learner.h, and the two are tested to agree.
//
// Every decision is a (UAV, key) pair: key 0 is the null action (or a method's HOLD) and key
// j + 1 is task j. The trainer stores these pairs and the learner scores them, so a method may
// make several decisions per macro step (Dispatcher::WantsAnother) without the trainer knowing
// its structure.

#include <memory>

#include "core/infer/normalizer.h"
#include "core/sim/observation.h"
#include "core/sim/types.h"
#include "core/util/rng.h"

namespace tsrl {

class WeightFile;

// The frozen observation statistics every learned dispatcher's policy.bin carries ("norm_uav",
// "norm_task", "norm_global").
struct ObservationNormalizers {
  RunningMeanStd uav, task, global;
  static ObservationNormalizers Load(const WeightFile& weights);
};

class DispatchPolicy {
 public:
  virtual ~DispatchPolicy() = default;
  // A copy that shares the (immutable) weights and has its own scratch and decision state.
  virtual std::unique_ptr<DispatchPolicy> Clone() const = 0;
  // A decision on `obs` (obs.any_valid). Greedy takes the argmax; otherwise samples with `rng`.
  // From the second decision of a macro step on (obs.decision > 0) it may be Stop().
  virtual MacroAction Decide(const DispatchObservation& obs, bool greedy, Rng* rng) = 0;
  // log pi(a | obs) of a decision (a.task = kNoTask: key 0), as the learner scores it: the
  // conformance test holds the two to 1e-5.
  virtual double LogProb(const DispatchObservation& obs, MacroAction a) = 0;
  // After a decision: does the method decide again in this macro step?
  virtual bool WantsAnother() const { return false; }
  // The decision this method's network should learn where a one-decision-per-step teacher (SFG,
  // for behaviour cloning) chose `teacher` on this observation; advances the same state Decide
  // does. The default takes the teacher's decision as the macro step's only one.
  virtual MacroAction Imitate(const DispatchObservation& obs, MacroAction teacher) {
    return obs.decision == 0 ? teacher : MacroAction::Stop();
  }
};

}  // namespace tsrl
