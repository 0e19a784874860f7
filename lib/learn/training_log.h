#pragma once
// What both training stages keep across a --resume besides their networks: the CSV tables they
// append a row to per update or validation (curve.csv, val.csv), and the PPO bookkeeping
// (optimiser, shuffling and sampling RNGs, step and update counters, the best validation score).
// Also the pieces of a training run's life both stages share: refusing to overwrite a run,
// the common curve.csv columns, and the final counters.

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/config/run_folder.h"
#include "core/eval/paired.h"
#include "core/policy/policy.h"
#include "core/sim/env.h"
#include "core/sim/scenario.h"
#include "core/util/csv.h"
#include "learn/checkpoint.h"
#include "learn/ppo.h"
#include "learn/training_result.h"

namespace tsrl {

class TrainingTable {
 public:
  TrainingTable(std::string path, std::vector<std::string> columns)
      : path_(std::move(path)), columns_(std::move(columns)) {}
  void Append(std::string row) { rows_.push_back(std::move(row)); }
  // The rows of an existing file (after a --resume).
  void Reload();
  // Rewrites the file atomically.
  void Write() const;
  size_t size() const { return rows_.size(); }

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::vector<std::string> rows_;  // each with its newline
};

struct TrainingProgress {
  int64_t steps = 0;
  int updates = 0;
  double best_score = -1e300;
  int best_update = -1;
};

void SaveTrainingState(CheckpointWriter* ck, Ppo& ppo, const Rng& rng, const TrainingProgress& p);
void LoadTrainingState(CheckpointReader* ck, Ppo* ppo, Rng* rng, TrainingProgress* p);

std::string CheckpointPath(const std::string& out_dir);

// What a checkpoint must match, besides the config, for --resume to continue it ("method" ->
// "deco", "data" -> a fingerprint of the city folder, ...): none of it is in config.yaml.
using RunIdentity = std::map<std::string, std::string>;
void SaveIdentity(CheckpointWriter* ck, const RunIdentity& identity);
// A digest of the named files of `dir` (their SHA-256 digests, hashed), "" when one is missing.
std::string FilesFingerprint(const std::string& dir, const std::vector<std::string>& names);
// The fingerprint of a velocity-controller folder a train-high run flies (its identity's "low").
std::string LowFingerprint(const std::string& low_dir);

// Whether the training run in `out_dir` (which the caller has locked) continues its checkpoint.
// Without `resume` a folder holding a checkpoint is refused (a finished or interrupted run is
// never overwritten by accident); with it, the run continues that checkpoint, refusing a config
// that differs from the checkpoint's in anything but the budget (*.train.total_steps) or an
// identity that differs, and starting fresh, with a note, when there is none. Throws UsageError
// naming what differs; reads only.
bool ContinuesCheckpoint(const std::string& out_dir, const Config& config,
                         const RunIdentity& identity, bool resume);

// One environment's episode in flight (its day, simulator and, when there is one, scripted
// dispatcher state) under `key`, so a resumed run continues it exactly instead of starting a
// new day.
void SaveEpisode(CheckpointWriter* ck, const std::string& key, const SensingEnv& env,
                 const Dispatcher* dispatcher);
// Rebuilds the day from `source`, resets `dispatcher` for it and restores both states.
void RestoreEpisode(CheckpointReader* ck, const std::string& key, const ScenarioSource& source,
                    SensingEnv* env, Dispatcher* dispatcher, std::unique_ptr<DayScenario>* day);
void SaveDoubles(CheckpointWriter* ck, const std::string& key, const std::vector<double>& values);
// Throws UsageError when the saved vector does not have `size` values (a changed config).
std::vector<double> RestoreDoubles(CheckpointReader* ck, const std::string& key, size_t size);

// TSRL_FAULT_INJECT=interrupt-after-update:N (docs/running.md §6): the update after which a
// training run interrupts itself as if it got SIGINT, or -1.
int InjectedUpdateInterrupt();

// val.csv: update, step, profit (mean J over the validation episodes), its paired Δ against the
// best policy so far with the 95 % interval (fractions), the stage's `extra` columns, best.
// val.csv's header: the common columns, the stage's `extra`, the paired Δ against the starting
// policy and (when `reference` is not empty) against that method, then `best`.
std::vector<std::string> ValColumns(const std::vector<std::string>& extra,
                                    const std::string& reference = "");
// Whether a candidate with paired Δ `vs_kept` against the kept policy replaces it.
inline bool Improves(const PairedDelta& vs_kept, SelectRule rule) {
  return rule == SelectRule::kMean ? vs_kept.delta > 0
                                   : vs_kept.significant() && vs_kept.ci_low > 0;
}

// One model-selection step of either stage (docs/methods.md §12): the candidate's paired Δ
// against the kept policy and whether it replaces it (the first candidate always does). When it
// does, `kept_profits` and `progress` (best score and update) now describe it.
struct SelectionStep {
  PairedDelta vs_kept;
  bool had_kept = false;
  bool keep = false;
};
SelectionStep SelectCandidate(const std::vector<double>& profits, double profit, SelectRule rule,
                              std::vector<double>* kept_profits, TrainingProgress* progress);

// The first six columns of a val.csv row; the Δ columns are empty for the first candidate.
CsvLine ValRow(int update, int64_t step, double profit, const PairedDelta& vs_best, bool has_best);
// A paired Δ's three columns (relative mean and its 95 % interval).
void AddPairedDelta(const PairedDelta& d, CsvLine* row);

// curve.csv: the columns both stages write, then the stage's `extra` ones.
std::vector<std::string> CurveColumns(const std::vector<std::string>& extra = {});

// A curve.csv row with the common columns filled; the caller adds its extra ones, then
// AddDiagnostics, and Finish()es.
CsvLine CurveRow(int64_t step, double episode_return, const PpoStats& st, double energy_per_km,
                 double late_rate, double samples_per_s);
// The last columns of a curve.csv row: the update's diagnostics and the reward scaler's std.
void AddDiagnostics(const PpoStats& st, double reward_std, CsvLine* row);

// The counters of a finished run; `first_step` is where this invocation started (after a resume).
TrainingResult FinishedRun(const TrainingProgress& p, int64_t first_step,
                           std::chrono::steady_clock::time_point start);

// Where a run's wall time goes (timing.csv): every moment since construction is counted toward
// the phase named at the next Mark(), so the phases sum to the wall time.
class PhaseClock {
 public:
  PhaseClock();
  // Counts the time since the previous mark (or the start) toward `phase`. A stage's sub-phases
  // are named "<phase>: <part>" ("update: backward"); what no part claims stays with the phase.
  void Mark(std::string_view phase);
  double total_seconds() const;
  // Called with the phase of every Mark of every clock, after the phase's work: lets a tool
  // attribute its own counts to the phases (make bench counts the GEMM multiply-adds of each).
  // Null, the default, calls nothing.
  using MarkObserver = void (*)(std::string_view phase);
  static void SetMarkObserver(MarkObserver observer);
  // phase, seconds, share (of the total), in the order the phases first appeared.
  std::string Csv() const;
  // "collect 61 %, update 30 %, ..." for the log.
  std::string Shares() const;

 private:
  std::vector<std::pair<std::string, double>> phases_;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace tsrl
