#pragma once
// The Lookahead a planner is handed by whatever runs its episode (docs/methods.md §17): each
// question is answered by forks of the live episode, one per (first decision, future), each
// played by the planner's base dispatcher under the episode's speed controller to the horizon.
// The forks run on a worker pool when one is given, each on a scratch environment of its own
// (reused: a fork allocates nothing once warm); the answer is the same for any thread count.

#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "core/config/config.h"
#include "core/plan/future.h"
#include "core/policy/lookahead.h"
#include "core/policy/policy.h"
#include "core/sim/env.h"

namespace tsrl {

class WorkerPool;

// What the runner supplies besides the live environment.
struct PlanningResources {
  const ScenarioSource* source = nullptr;  // the city: sampled futures draw its train days
  // A speed controller like the episode's (forks fly their own; the registered ones keep no
  // state between micro steps, so a fresh one flies as the episode's does).
  std::function<std::unique_ptr<SpeedController>()> make_speed;
  WorkerPool* pool = nullptr;  // null: the forks run on the caller's thread
};

class ForkingLookahead : public Lookahead {
 public:
  // `live` is the environment the planner's episode runs in; `config` its config (fleet size
  // included). Both must outlive this.
  ForkingLookahead(const Config& config, const SensingEnv* live, PlanSpec spec,
                   PlanningResources resources);
  ~ForkingLookahead() override;

  // At each episode's start, after the live environment's Reset.
  void Start(uint64_t episode_seed);
  void Evaluate(const LookaheadQuery& query, std::span<double> value) override;

  // The base dispatcher changed (a trainer's policy after an update): forks build it again.
  void DropBases();
  // Forks played so far (for the benchmarks and the logs).
  int64_t forks_played() const { return forks_played_; }

 private:
  struct Worker;
  Worker* Acquire();
  void Release(Worker* worker);
  double PlayFork(Worker& w, const DayScenario& day, MacroAction first,
                  const LookaheadQuery& query);

  Config config_;
  const SensingEnv* live_;
  PlanSpec spec_;
  PlanningResources resources_;
  std::unique_ptr<Future> future_;
  uint64_t episode_seed_ = 0;
  int horizon_steps_ = 0;  // 0: to the day's end
  std::mutex mutex_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::vector<Worker*> idle_;
  std::vector<double> per_fork_;
  int64_t forks_played_ = 0;
};

}  // namespace tsrl
