#pragma once
// The two component kinds a method is made of (docs/methods.md §1): a sensing dispatcher and a
// speed controller. Both are created by name from the registry (registry.h).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/policy/lookahead.h"
#include "core/sim/observation.h"
#include "core/sim/types.h"
#include "core/util/byte_stream.h"

namespace tsrl {

class Dispatcher {
 public:
  virtual ~Dispatcher() = default;
  // Called at the start of every episode with that episode's seed.
  virtual void Reset(uint64_t episode_seed) {}
  // A decision at a macro step, only called when obs.any_valid. Must return a pair the masks
  // allow; {i, MacroAction::kNoTask} (the null action) is always allowed for a valid UAV.
  // A macro step may hold an ordered list of decisions (PlayDispatchStep): after each one is
  // applied, a dispatcher that WantsAnother() is asked again on the rebuilt observation
  // (obs.decision counts them), and may then answer MacroAction::Stop().
  virtual MacroAction Decide(const DispatchObservation& obs) = 0;
  // Asked after each applied decision; one decision per macro step unless overridden.
  virtual bool WantsAnother() const { return false; }
  // State carried from one decision to the next (e.g. an RNG), for training checkpoints taken
  // in the middle of an episode. Stateless dispatchers keep the defaults.
  virtual void SaveState(ByteWriter* out) const {}
  virtual void LoadState(ByteReader* in) {}

  // Optional: the dispatcher's preference over obs's pairs, higher first, written into `scores`
  // (num_uavs x num_tasks, laid out as obs.added_distance_m; invalid pairs are ignored). A
  // planner over this dispatcher tries its best-ranked pairs. False: it has no ranking.
  virtual bool RankPairs(const DispatchObservation& obs, std::vector<float>* scores) {
    return false;
  }

  // Planners only (docs/methods.md §17): what their lookahead must play. Whatever runs the
  // episode builds a Lookahead for it and hands it over before Reset (SetLookahead).
  virtual const PlanSpec* plan_spec() const { return nullptr; }
  virtual void SetLookahead(Lookahead* lookahead) {}
};

class SpeedController {
 public:
  virtual ~SpeedController() = default;
  // The airspeed (fraction of v_max) the feasibility estimator plans with for this controller.
  virtual double planning_fraction() const = 0;
  virtual void Reset(uint64_t episode_seed) {}
  // Whether Act reads the rows' features: a constant speed only needs to know which UAVs fly,
  // and building the features (each UAV's planned margins) is most of a v_max micro step.
  virtual bool reads_features() const { return true; }
  // Writes one airspeed, as a fraction of v_max, per row of `obs`.
  virtual void Act(const SpeedObservation& obs, std::span<double> fraction) = 0;
};

}  // namespace tsrl
