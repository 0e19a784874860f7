#pragma once
// The simulator as a batched, Gymnasium-style environment over the dispatcher's decisions
// (docs/python.md): what the Python module `tsrl` steps. Each of `num_envs` environments plays
// one day at a time and stops at every decision point: a macro step at which some UAV has a
// valid task. step() applies each environment's decisions, flies the micro steps under the
// speed controller to the next decision point, and starts the next day when one ends
// (auto-reset). The reward is ΔJ; the shaping terms of train-high come separately.
//
// Between two decision points an environment is exactly EpisodeRunner's episode (episode.h), so
// a day played here with SFG's decisions has the profit `tsrl eval --baseline SFG` reports.
// Environments are independent: stepping them on any number of threads gives the same results.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/eval/episode.h"
#include "core/policy/registry.h"
#include "core/sim/env.h"
#include "core/sim/reward.h"
#include "core/sim/scenario.h"
#include "core/util/error.h"

namespace tsrl {

class WorkerPool;

struct VectorEnvOptions {
  DaySplit split = DaySplit::kTrain;
  int num_envs = 1;
  uint64_t seed = 0;
  std::string speed = "max";  // a registered speed controller
  std::string low_dir;        // for speed = learned
  std::string tuned_dir;      // for speed = tuned
  int threads = 1;
  // A fixed list of episodes instead of days drawn from the split: environment e plays
  // episodes e, e + num_envs, e + 2 num_envs, ... and then starts its own list again.
  std::vector<EpisodeKey> episodes;
};

// Where step() and reset() write, one block of rows per environment (row-major, contiguous):
// the observation of docs/model.md §13 and the per-environment values of `info`. The caller
// owns the memory (numpy arrays in the Python module); sizes follow VectorDispatchEnv's shape.
struct VectorEnvBuffers {
  float *uav = nullptr, *task = nullptr, *global = nullptr;
  uint8_t *uav_mask = nullptr, *task_mask = nullptr, *pair_mask = nullptr, *carrying = nullptr;
  float *added_distance_m = nullptr, *distance_m = nullptr;
  // Per environment: the step's reward (ΔJ), whether its day ended in this step, the shaping
  // terms over the step, J and its parts so far, and the episode being played.
  double *reward = nullptr, *reward_timeout = nullptr, *reward_shape = nullptr;
  uint8_t* terminated = nullptr;
  double *profit = nullptr, *sensing_profit = nullptr, *delivery_profit = nullptr,
         *energy_cost = nullptr, *time_min = nullptr;
  int32_t *micro_step = nullptr, *day = nullptr;  // day: days since 1970-01-01
  int64_t* episode_seed = nullptr;
};

// The metrics of a day an environment finished, with the episode it was.
struct FinishedEpisode {
  int env = 0;
  EpisodeKey key;
  EpisodeMetrics metrics;
};

// An action the masks refuse, or of the wrong form: nothing was applied to any environment.
class InvalidAction : public UsageError {
 public:
  using UsageError::UsageError;
};

class VectorDispatchEnv {
 public:
  // Throws UsageError for an unknown speed controller, a missing model folder, a split without
  // days, or episodes on days the city lacks.
  VectorDispatchEnv(std::shared_ptr<const ScenarioSource> source, const Config& config,
                    VectorEnvOptions options);
  ~VectorDispatchEnv();
  VectorDispatchEnv(const VectorDispatchEnv&) = delete;
  VectorDispatchEnv& operator=(const VectorDispatchEnv&) = delete;

  int num_envs() const { return static_cast<int>(envs_.size()); }
  int num_uavs() const { return config_.uav.count; }
  int num_tasks() const { return config_.sensing.count; }
  const Config& config() const { return config_; }
  bool started() const { return started_; }

  // Starts every environment on its next episode; `seed` restarts the draw of days and
  // episode seeds (or the fixed list) as if the environment were new with that seed, and
  // without one the draw goes on where it was.
  void Reset(std::optional<uint64_t> seed, const VectorEnvBuffers& out);
  // `actions[e]` is environment e's ordered list of (UAV, task) decisions (task kNoTask for
  // the null action); an empty list makes none. Throws InvalidAction naming the environment,
  // the decision and the reason, with every environment as it was, when any decision is not
  // allowed by the masks of the state the previous decisions left. Throws UsageError before
  // the first Reset; after any other failure the environments need a Reset.
  void Step(const std::vector<std::vector<MacroAction>>& actions, const VectorEnvBuffers& out);
  // The days finished by the last Step or Reset, in environment order: at most one per
  // environment ended by the decisions, plus any days without a single decision point that
  // were played through after it.
  const std::vector<FinishedEpisode>& finished() const { return finished_; }
  // Environment e's current observation (for the heuristics and tests).
  const DispatchObservation& observation(int e) const;

 private:
  struct Slot;

  // Starts environment e's next day with a decision point (days without one are played
  // through and added to slot.finished).
  void StartEpisode(Slot& slot, int e);
  void CollectFinished();
  size_t FirstFixed(int e) const;
  void FlyToDecision(Slot& slot);
  void Write(int e, const VectorEnvBuffers& out) const;
  // Checks one environment's decisions, applying them when there are several (each is checked
  // against the state the previous one left); returns the reason of the first refused one.
  std::string CheckAndApplyList(Slot& slot, const std::vector<MacroAction>& list, int* refused);
  void Restore(Slot& slot);
  void ForEachEnv(const std::function<void(int)>& work);

  std::shared_ptr<const ScenarioSource> source_;
  Config config_;
  VectorEnvOptions options_;
  std::vector<Date> days_;
  std::vector<std::unique_ptr<Slot>> envs_;
  std::vector<FinishedEpisode> finished_;
  std::unique_ptr<WorkerPool> pool_;
  bool seeded_ = false;   // the draw has been started by a reset
  bool started_ = false;  // a reset succeeded and no step failed since (other than a refusal)
};

}  // namespace tsrl
