#pragma once
// A learned dispatcher's torch-free inference: what `eval` plays and what the Stage II rollouts
// sample from. One implementation per architecture (TSRL's TsrlModel, DECO, ...), each built
// from exported weights by its entry in core/policy/learned_methods.h; the libtorch twin that
// trains it implements learn/dispatch_learner.h, and the two are tested to agree.
//
// Every decision is a (UAV, key) pair: key 0 is the null action (or a method's HOLD) and key
// j + 1 is task j. The trainer stores these pairs and the learner scores them, so a method may
// make several decisions per macro step (Dispatcher::WantsAnother) without the trainer knowing
// its structure.

#include <memory>
#include <vector>

#include "core/infer/normalizer.h"
#include "core/sim/observation.h"
#include "core/sim/types.h"
#include "core/util/byte_stream.h"
#include "core/util/rng.h"

namespace tsrl {

class WeightFile;

// The observation's UAV, task and global rows after normalisation (reused scratch).
struct NormalizedRows {
  std::vector<float> uav, task, global;
};

// The frozen observation statistics every learned dispatcher's policy.bin carries ("norm_uav",
// "norm_task", "norm_global").
struct ObservationNormalizers {
  RunningMeanStd uav, task, global;
  static ObservationNormalizers Load(const WeightFile& weights);
  void Apply(const DispatchObservation& obs, NormalizedRows* out) const;
};

// A decision a policy makes about itself rather than the world (DyPS: a UAV's role for the
// current role period). The trainer stores it as a row with the observation of the Decide that
// made it and trains it by the same PPO; `context` is its row context (ContextWidth() floats).
struct InnerDecision {
  int uav = -1;
  int key = 0;
  std::vector<float> context;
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

  // For methods with state of their own across macro steps (DyPS's roles and trajectories);
  // the stateless ones keep the defaults.
  // A new episode begins (the dispatcher's Reset, or the trainer's new day).
  virtual void Reset(uint64_t episode_seed) {}
  // What the learner needs beside the observation to score a decision: ContextWidth() floats
  // per stored row (DyPS: the deciding UAV's role), written by RowContext for decision `a`.
  virtual int ContextWidth() const { return 0; }
  virtual void RowContext(MacroAction a, float* out) const {}
  // The inner decisions the last Decide made before the decision it returned (and forgets them).
  virtual std::vector<InnerDecision> TakeInnerDecisions() { return {}; }
  // The trainer refreshed the weights mid-episode: this policy (with the new ones) continues
  // the episode `previous` was playing.
  virtual void TakeEpisodeStateFrom(DispatchPolicy& previous) {}
  // The episode state between macro steps, for training checkpoints (after Reset(seed) of the
  // same episode, LoadState restores what SaveState wrote).
  virtual void SaveState(ByteWriter* out) const {}
  virtual void LoadState(ByteReader* in) {}
};

}  // namespace tsrl
