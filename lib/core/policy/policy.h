#pragma once
// The two component kinds a method is made of (docs/methods.md §1): a sensing dispatcher and a
// speed controller. Both are created by name from the registry (registry.h).

#include <cstdint>
#include <span>
#include <string>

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
};

class SpeedController {
 public:
  virtual ~SpeedController() = default;
  // The airspeed (fraction of v_max) the feasibility estimator plans with for this controller.
  virtual double planning_fraction() const = 0;
  virtual void Reset(uint64_t episode_seed) {}
  // Writes one airspeed, as a fraction of v_max, per row of `obs`.
  virtual void Act(const SpeedObservation& obs, std::span<double> fraction) = 0;
};

}  // namespace tsrl
