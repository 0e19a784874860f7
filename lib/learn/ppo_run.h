#pragma once
// One PPO training run, the life cycle both stages share (docs/methods.md §12): the run folder
// and `--resume`, the transition store feeding GAE, the update, validate-and-select,
// checkpoints, curve.csv and val.csv, timing.csv and the summary. A stage derives from PpoRun
// and gives only its own steps: starting (cloning SFG, the best constant airspeed), its
// environments, collecting a rollout, scoring stored actions, playing the validation episodes
// and exporting its policy (learn/train_low.cpp, learn/train_high.cpp). Run(), in the shape of
// CleanRL's loop:
//
//   open the folder (locked; a checkpoint is only continued with --resume)
//   restore the checkpoint, or Start() the stage
//   Sync() the acting copy, SetUpEnvs(), validate the starting policy (the first candidate)
//   until the budget: Collect -> PPO update -> Sync -> curve row -> [validate and select]
//                     -> [curves + checkpoint]
//   last_policy.bin, the summary, the manifest marked complete

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/config/run_folder.h"
#include "core/eval/episode.h"
#include "core/infer/normalizer.h"
#include "core/sim/scenario.h"
#include "core/util/rng.h"
#include "learn/checkpoint.h"
#include "learn/ppo.h"
#include "learn/training_log.h"
#include "learn/training_result.h"
#include "learn/transition_store.h"

namespace tsrl {

class Progress;

// A val.csv column of the stage: the mean over the validation episodes of `value`.
struct ValColumn {
  std::string name;
  int decimals = 2;
  std::function<double(const EpisodeMetrics&)> value;
};

// What a stage is: its names, budget and the shape of its rollouts and tables.
struct StageSpec {
  std::string command;   // "train-high": the log, the progress bar, the RNG stream's name
  std::string unit;      // what one sample is, e.g. "decisions"
  std::string seed_key;  // "high.train.seed", recorded in the manifest
  uint64_t seed = 0;
  int64_t total_steps = 0;  // samples
  int eval_every = 1, checkpoint_every = 1;
  SelectRule select = SelectRule::kSignificant;
  int val_days = 0, val_seeds = 1;
  PpoConfig ppo;
  int agents = 1;                          // transitions open at once (and reward scaler streams)
  bool discounted = false;                 // rows carry their own discount (TransitionStore)
  std::vector<std::string> curve_columns;  // after the common ones
  std::vector<ValColumn> val_columns;
  // A fixed method every candidate is also compared with on the validation episodes (val.csv's
  // delta_vs_<name>), e.g. "sfg"; empty for none.
  std::string reference;
};

// A stage's spec with what every *.train config names alike (budget, validation, seed) and the
// stage's `ppo` section; the stage adds its agents and columns.
template <class TrainConfig>
StageSpec SpecOf(const TrainConfig& t, const PpoConfig& ppo, std::string command, std::string unit,
                 std::string seed_key) {
  StageSpec s;
  s.command = std::move(command);
  s.unit = std::move(unit);
  s.seed_key = std::move(seed_key);
  s.seed = t.seed;
  s.total_steps = t.total_steps;
  s.eval_every = t.eval_every;
  s.checkpoint_every = t.checkpoint_every;
  s.select = t.select;
  s.val_days = t.val_days;
  s.val_seeds = t.val_seeds;
  s.ppo = ppo;
  return s;
}

// Where the run lives.
struct RunPlace {
  std::string data_dir, out_dir;
  bool resume = false;
  RunInfo run;
};

// One validation of the current policy: the mean profit, the per-episode profits model
// selection pairs, and the stage's columns.
struct Validation {
  std::vector<double> profits;
  double profit = 0;
  std::vector<double> columns;  // StageSpec::val_columns, in order
};

// The curve.csv window since the last update.
struct CurveWindow {
  double episode_return = 0, energy_per_km = 0, late_rate = 0;
  std::vector<std::pair<double, int>> columns;  // StageSpec::curve_columns: value, decimals
  std::string note;  // for the progress line, e.g. "day profit 45210"; may be empty
};

class PpoRun {
 public:
  virtual ~PpoRun() = default;
  TrainingResult Run();

 protected:
  PpoRun(const Config& config, StageSpec spec, RunPlace place);

  // ---- the stage's steps
  // The network PPO trains (its parameters, the checkpoint's "key").
  virtual torch::nn::Module& network() = 0;
  virtual std::string network_key() const = 0;
  // A fresh run's start, before the environments exist (ppo() exists).
  virtual void Start() = 0;
  // The stage's own state from a checkpoint (everything but the environments).
  virtual void Restore(CheckpointReader& checkpoint) = 0;
  virtual void Save(CheckpointWriter* checkpoint) const = 0;
  // Builds the environments: fresh on random train days, or as the checkpoint left them.
  virtual void SetUpEnvs(CheckpointReader* restore_from) = 0;
  // Refreshes the torch-free acting copy from the network (after every update).
  virtual void Sync() = 0;
  // Plays until the rollout holds ppo.rollout rows, storing them in transitions(); returns them.
  virtual int Collect() = 0;
  // Scores the stored actions of the rollout's rows (valid until the next Collect).
  virtual EvaluateFn Evaluator(int rows) = 0;
  // The critic at the bootstrap states, in TransitionStore order (at least one).
  virtual std::vector<float> BootstrapValues() = 0;
  // The policy gradient's credit of each row, given GAE's (the critic still fits GAE's
  // returns): train-high's branch advantages replace it; by default it stays.
  virtual void ReplaceAdvantages(std::vector<float>* advantages) {}
  // Rows of this rollout with the log-probability the acting policy gave them (a sample), for
  // the update's check against libtorch; none by default.
  virtual const BehaviourLogProbs* CollectedLogProbs() const { return nullptr; }
  // Plays the validation episodes with the greedy acting copy.
  virtual std::vector<EpisodeMetrics> PlayValidation() = 0;
  // Plays them with StageSpec::reference (called once per process, when there is one).
  virtual std::vector<EpisodeMetrics> PlayReference() { return {}; }
  // The candidate just validated replaces the kept policy: write policy.bin and its card.
  virtual void KeepPolicy(const Validation& validation) = 0;
  virtual void ExportPolicy(const std::string& path) = 0;
  // The curve's window since the last call, which starts a new one.
  virtual CurveWindow TakeCurveWindow() = 0;
  // After the last update: the stage's check of the kept policy on episodes selection never
  // saw, as facts for the manifest (none by default).
  virtual std::map<std::string, std::string> Confirm() { return {}; }
  // The stdout summary of a finished run, and facts for the manifest.
  virtual std::string Summary(const TrainingResult& result, bool resumed) = 0;
  virtual std::map<std::string, std::string> ManifestFacts() const { return {}; }
  // What a resumed run must match besides the config and the data (the method, Stage I).
  virtual RunIdentity Identity() const { return {}; }

  // ---- what the stages share
  Ppo& ppo() { return *ppo_; }
  const Ppo& ppo() const { return *ppo_; }
  TransitionStore& transitions() { return transitions_; }
  Rng& rng() { return rng_; }
  // Where the stage's own steps spend their time: Mark("collect: <part>") and the like.
  PhaseClock& clock() { return clock_; }
  const TrainingProgress& progress() const { return progress_; }
  // The reward PPO learns from: scaled by the agent's return statistics when
  // ppo.normalize_rewards.
  float ScaleReward(int agent, double reward, bool terminal);
  RewardScaler& reward_scaler() { return scaler_; }
  const std::vector<EpisodeKey>& val_episodes() const { return val_episodes_; }
  // Means over validation episodes: profit and the stage's val.csv columns.
  Validation Summarise(const std::vector<EpisodeMetrics>& metrics) const;
  // A training episode: a random train day and episode seed, drawn from `rng` in that order.
  std::unique_ptr<DayScenario> DrawTrainDay(Rng* rng) const;
  const std::string& out_dir() const { return place_.out_dir; }
  int threads() const { return place_.run.threads; }

  const Config config_;
  const StageSpec spec_;
  const RunPlace place_;
  const ScenarioSource source_;

 private:
  RunIdentity FullIdentity() const;
  void RestoreCheckpoint(CheckpointReader& checkpoint);
  PpoStats Update(int rows);
  void ValidateAndSelect();
  void AppendCurveRow(const PpoStats& stats, double samples_per_s, Progress* bar);
  void SaveCheckpoint();
  // curve.csv, val.csv and the checkpoint, as they stand.
  void SaveProgress();

  std::vector<Date> train_days_;
  std::vector<EpisodeKey> val_episodes_;
  std::optional<Ppo> ppo_;
  TransitionStore transitions_;
  RewardScaler scaler_;
  Rng rng_;
  TrainingProgress progress_;
  std::vector<double> best_profits_;       // the kept policy's validation profits, per episode
  std::vector<double> start_profits_;      // the starting policy's
  std::vector<double> reference_profits_;  // StageSpec::reference's (played, never saved)
  TrainingTable curve_, val_;
  PhaseClock clock_;
  RunIdentity identity_;
};

// The network's initial weights depend only on the training seed and `stream` (torch's
// generator is process-global): call just before building the network.
void SeedNetworkInit(uint64_t seed, const char* stream);

}  // namespace tsrl
