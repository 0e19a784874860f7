#pragma once
// The two component kinds a method is made of (SPEC 4): a sensing dispatcher and a speed
// controller. Both are created by name from the registry (registry.h).

#include <cstdint>
#include <span>
#include <string>

#include "core/sim/observation.h"
#include "core/sim/types.h"

namespace tsrl {

class Dispatcher {
 public:
  virtual ~Dispatcher() = default;
  // Called at the start of every episode with that episode's seed.
  virtual void Reset(uint64_t episode_seed) {}
  // One decision per macro step, only called when obs.any_valid. Must return a pair the masks
  // allow; {i, MacroAction::kNoTask} (the null action) is always allowed for a valid UAV.
  virtual MacroAction Decide(const DispatchObservation& obs) = 0;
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
