#pragma once
// Runs whole episodes: a dispatcher every K micro steps, a speed controller every micro step.

#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "core/plan/fork_lookahead.h"
#include "core/policy/dispatch_step.h"
#include "core/policy/policy.h"
#include "core/sim/env.h"
#include "core/sim/scenario.h"

namespace tsrl {

struct EpisodeOutcome {
  EpisodeMetrics metrics;
  std::vector<double> decision_us;  // observation build + decision, per dispatcher decision
};

// Owns the observation buffers so that running many episodes allocates nothing per step.
class EpisodeRunner {
 public:
  EpisodeRunner(SensingEnv* env, Dispatcher* dispatcher, SpeedController* speed);
  ~EpisodeRunner();
  // Where a planner's forks come from (docs/methods.md §17): a planner dispatcher plays only
  // after this (Run throws otherwise); for any other it changes nothing.
  void EnablePlanning(PlanningResources resources);
  // Plays `day` to the end. `sink` (optional) receives events and step ends; forks never do.
  EpisodeOutcome Run(const DayScenario& day, EventSink* sink = nullptr);

 private:
  void StartLookahead(const DayScenario& day);

  SensingEnv* env_;
  Dispatcher* dispatcher_;
  SpeedController* speed_;
  DispatchObservation obs_;
  SpeedObservation speed_obs_;
  std::vector<double> fractions_, airspeeds_;
  std::optional<PlanningResources> planning_;
  std::unique_ptr<ForkingLookahead> lookahead_;
};

// One episode to play: a day and the seed of its sensing tasks and random choices.
struct EpisodeKey {
  Date date;
  uint64_t seed = 0;
};
// Every (day, seed) of `days` x `seeds`, days outermost.
std::vector<EpisodeKey> EpisodeGrid(const std::vector<Date>& days, int seeds);

// The two components one worker plays with.
struct Components {
  std::unique_ptr<Dispatcher> dispatcher;
  std::unique_ptr<SpeedController> speed;
};

// Plays `episodes` with `config` (its fleet size), on `threads` workers, each with components
// from `make` (called once per worker), and returns the metrics in the order of `episodes`:
// the same for any thread count. What validation, model selection and speed tuning compare.
std::vector<EpisodeMetrics> PlayEpisodes(const ScenarioSource& source, const Config& config,
                                         const std::vector<EpisodeKey>& episodes,
                                         const std::function<Components()>& make, int threads);

// The profits of a PlayEpisodes result, for paired comparisons.
std::vector<double> Profits(const std::vector<EpisodeMetrics>& metrics);

}  // namespace tsrl
