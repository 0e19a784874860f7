#pragma once
// What both training stages keep across a --resume besides their networks: the CSV tables they
// append a row to per update or validation (curve.csv, val.csv), and the PPO bookkeeping
// (optimiser, shuffling and sampling RNGs, step and update counters, the best validation score).

#include <string>
#include <vector>

#include "learn/checkpoint.h"
#include "learn/ppo.h"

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

}  // namespace tsrl
