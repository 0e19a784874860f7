#pragma once
// Runs whole episodes: a dispatcher every K micro steps, a speed controller every micro step.

#include <vector>

#include "core/policy/policy.h"
#include "core/sim/env.h"

namespace tsrl {

struct EpisodeOutcome {
  EpisodeMetrics metrics;
  std::vector<double> decision_us;  // observation build + decision, per dispatcher decision
};

// Owns the observation buffers so that running many episodes allocates nothing per step.
class EpisodeRunner {
 public:
  EpisodeRunner(SensingEnv* env, Dispatcher* dispatcher, SpeedController* speed);
  // Plays `day` to the end. `sink` (optional) receives events and step ends.
  EpisodeOutcome Run(const DayScenario& day, EventSink* sink = nullptr);

 private:
  SensingEnv* env_;
  Dispatcher* dispatcher_;
  SpeedController* speed_;
  DispatchObservation obs_;
  SpeedObservation speed_obs_;
  std::vector<double> fractions_, airspeeds_;
};

}  // namespace tsrl
