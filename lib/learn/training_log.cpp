#include "learn/training_log.h"

#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/strings.h"

namespace tsrl {

void TrainingTable::Reload() {
  rows_.clear();
  if (!FileExists(path_)) return;
  auto lines = Split(ReadFile(path_), '\n');
  for (size_t k = 1; k < lines.size(); ++k)
    if (!lines[k].empty()) rows_.push_back(lines[k] + "\n");
}

void TrainingTable::Write() const {
  std::string out = CsvHeader(columns_);
  for (const auto& r : rows_) out += r;
  WriteFileAtomically(path_, out);
}

void SaveTrainingState(CheckpointWriter* ck, Ppo& ppo, const Rng& rng, const TrainingProgress& p) {
  ck->Optimizer("optimizer", ppo.optimizer());
  ck->RngState("rng", rng);
  ck->RngState("shuffle_rng", ppo.shuffle_rng());
  ck->Int("steps", p.steps);
  ck->Int("updates", p.updates);
  ck->Double("best_score", p.best_score);
  ck->Int("best_update", p.best_update);
}

void LoadTrainingState(CheckpointReader* ck, Ppo* ppo, Rng* rng, TrainingProgress* p) {
  ck->Optimizer("optimizer", &ppo->optimizer());
  ck->RngState("rng", rng);
  ck->RngState("shuffle_rng", &ppo->shuffle_rng());
  p->steps = ck->Int("steps");
  p->updates = static_cast<int>(ck->Int("updates"));
  p->best_score = ck->Double("best_score");
  p->best_update = static_cast<int>(ck->Int("best_update"));
}

}  // namespace tsrl
