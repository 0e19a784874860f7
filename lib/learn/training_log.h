#pragma once
// What both training stages keep across a --resume besides their networks: the CSV tables they
// append a row to per update or validation (curve.csv, val.csv), and the PPO bookkeeping
// (optimiser, shuffling and sampling RNGs, step and update counters, the best validation score).
// Also the pieces of a training run's life both stages share: refusing to overwrite a run,
// the common curve.csv columns, and the final counters.

#include <chrono>
#include <initializer_list>
#include <string>
#include <vector>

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

// Whether a run in `out_dir` continues the checkpoint there. Throws UsageError when a checkpoint
// exists and `resume` is false: a finished or interrupted run is never overwritten by accident.
bool ContinuesCheckpoint(const std::string& out_dir, bool resume);

// curve.csv: the columns of SPEC 5 both stages write, then the stage's `extra` ones.
std::vector<std::string> CurveColumns(std::initializer_list<const char*> extra = {});

// A curve.csv row with the common columns filled; the caller adds its extra ones and Finish()es.
CsvLine CurveRow(int64_t step, double episode_return, const PpoStats& st, double energy_per_km,
                 double late_rate, double samples_per_s);

// The counters of a finished run; `first_step` is where this invocation started (after a resume).
TrainingResult FinishedRun(const TrainingProgress& p, int64_t first_step,
                           std::chrono::steady_clock::time_point start);

}  // namespace tsrl
