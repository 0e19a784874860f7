#include "learn/training_log.h"

#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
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

std::string CheckpointPath(const std::string& out_dir) {
  return JoinPath(out_dir, "checkpoint.pt");
}

bool ContinuesCheckpoint(const std::string& out_dir, bool resume) {
  const bool exists = FileExists(CheckpointPath(out_dir));
  if (exists && !resume)
    throw UsageError(out_dir +
                     " already holds a checkpoint: pass --resume to continue it or choose "
                     "another --out");
  return exists && resume;
}

std::vector<std::string> CurveColumns(std::initializer_list<const char*> extra) {
  std::vector<std::string> columns = {
      "step",     "episode_return", "policy_loss",   "value_loss", "entropy", "approx_kl",
      "clipfrac", "explained_var",  "energy_per_km", "late_rate",  "sps"};
  columns.insert(columns.end(), extra.begin(), extra.end());
  return columns;
}

CsvLine CurveRow(int64_t step, double episode_return, const PpoStats& st, double energy_per_km,
                 double late_rate, double samples_per_s) {
  CsvLine row;
  row.Add(step)
      .AddFixed(episode_return, 4)
      .AddFixed(st.policy_loss, 6)
      .AddFixed(st.value_loss, 6)
      .AddFixed(st.entropy, 6)
      .AddFixed(st.approx_kl, 7)
      .AddFixed(st.clipfrac, 5)
      .AddFixed(st.explained_var, 5)
      .AddFixed(energy_per_km, 2)
      .AddFixed(late_rate, 5)
      .AddFixed(samples_per_s, 1);
  return row;
}

TrainingResult FinishedRun(const TrainingProgress& p, int64_t first_step,
                           std::chrono::steady_clock::time_point start) {
  TrainingResult r;
  r.steps = p.steps;
  r.updates = p.updates;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.samples_per_s = r.seconds > 0 ? double(p.steps - first_step) / r.seconds : 0;
  r.best_val_score = p.best_score;
  r.best_update = p.best_update;
  return r;
}

}  // namespace tsrl
