#include "learn/training_log.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <filesystem>

#include "core/policy/learned_methods.h"
#include "core/policy/model_card.h"
#include "core/util/atomic_file.h"
#include "core/util/byte_stream.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/fault.h"
#include "core/util/log.h"
#include "core/util/sha256.h"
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

namespace {

// Keys whose change a resume accepts: the budget (the learning-rate schedule then follows the
// new one, so the run is no longer what either budget alone would give).
bool ResumeMayChange(const std::string& key) { return key.ends_with(".train.total_steps"); }

void CheckResumedConfig(const std::string& out_dir, const Config& config) {
  const std::string path = JoinPath(out_dir, "config.yaml");
  if (!FileExists(path))
    throw UsageError(out_dir + " holds a checkpoint but no config.yaml: it was not written by " +
                     "tsrl train-*; choose another --out");
  const Config saved = LoadConfigOver(path, {}, {});
  std::vector<std::string> changed;
  for (const auto& key : ConfigKeys()) {
    std::string before = ConfigValueText(saved, key), now = ConfigValueText(config, key);
    if (before == now) continue;
    if (ResumeMayChange(key)) {
      log::Warn(
          "--resume with {} changed from {} to {}: the learning-rate schedule follows the "
          "new budget",
          key, before, now);
      continue;
    }
    changed.push_back(key + " (" + before + " -> " + now + ")");
  }
  if (!changed.empty())
    throw UsageError("--resume: the config differs from the checkpoint's run in " +
                     Join(changed, ", ") +
                     "; resume with the same --config and --set, or train into another --out");
}

}  // namespace

// One "key=value" line per entry (keys and values are names and hex digests).
void SaveIdentity(CheckpointWriter* ck, const RunIdentity& identity) {
  std::string text;
  for (const auto& [key, value] : identity) text += key + "=" + value + "\n";
  ck->Bytes("identity", text);
}

std::string FilesFingerprint(const std::string& dir, const std::vector<std::string>& names) {
  std::string digests;
  for (const auto& name : names) {
    const std::string path = JoinPath(dir, name);
    if (!FileExists(path)) return "";
    digests += Sha256OfFile(path);
  }
  return Sha256Hex(digests);
}

std::string LowFingerprint(const std::string& low_dir) {
  return FilesFingerprint(low_dir, {"policy.bin", "low.yaml"});
}

namespace {

// What a checkpoint without an identity record can still tell (docs/formats.md §8.5): a
// train-high folder's model.yaml names its method and the Stage I folder it flew, whose digest
// is taken now if that folder is still there. The city's data cannot be checked.
RunIdentity IdentityFromModelCard(const std::string& out_dir) {
  RunIdentity identity;
  if (!FileExists(JoinPath(out_dir, "model.yaml"))) return identity;
  const ModelCard card = ReadModelCard(out_dir);
  try {
    identity["method"] = FindLearnedMethod(card.variant).name;
  } catch (const UsageError&) {
    identity["method"] = card.variant;
  }
  const std::string low = LowFingerprint(card.low_dir);
  if (!low.empty()) identity["low"] = low;
  return identity;
}

RunIdentity SavedIdentity(const std::string& path) {
  CheckpointReader ck(path);
  const std::string out_dir = std::filesystem::path(path).parent_path().string();
  if (!ck.Has("identity")) {
    log::Warn(
        "{} records no identity: the resume is checked against the folder's model.yaml "
        "where there is one; --data cannot be checked",
        path);
    return IdentityFromModelCard(out_dir);
  }
  RunIdentity saved;
  for (const std::string& line : Split(ck.Bytes("identity"), '\n')) {
    const size_t eq = line.find('=');
    if (eq != std::string::npos) saved[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return saved;
}

void CheckResumedIdentity(const std::string& path, const RunIdentity& identity) {
  const RunIdentity saved = SavedIdentity(path);
  std::vector<std::string> changed;
  for (const auto& [key, value] : identity) {
    auto it = saved.find(key);
    if (it != saved.end() && it->second != value)
      changed.push_back(key + " (" + it->second + " -> " + value + ")");
  }
  if (!changed.empty())
    throw UsageError("--resume: " + path + " was trained with another " + Join(changed, ", ") +
                     "; resume with the same --method, --data and --low, or train into another "
                     "--out");
}

}  // namespace

bool ContinuesCheckpoint(const std::string& out_dir, const Config& config,
                         const RunIdentity& identity, bool resume) {
  const std::string path = CheckpointPath(out_dir);
  const bool exists = FileExists(path);
  if (exists && !resume)
    throw UsageError(out_dir +
                     " already holds a checkpoint: pass --resume to continue it or choose "
                     "another --out");
  if (resume && !exists) log::Info("--resume: no checkpoint in {}, starting fresh", out_dir);
  if (!exists) return false;
  // The identity first: another method also changes config keys (w/o SR's lambda_shape), and
  // the method is what the user should hear about.
  CheckResumedIdentity(path, identity);
  CheckResumedConfig(out_dir, config);
  return true;
}

void SaveEpisode(CheckpointWriter* ck, const std::string& key, const SensingEnv& env,
                 const Dispatcher* dispatcher) {
  ByteWriter out;
  out.Put<int32_t>(env.day().date.days);
  out.Put<uint64_t>(env.day().seed);
  env.SaveState(&out);
  if (dispatcher) dispatcher->SaveState(&out);
  ck->Bytes(key, out.bytes());
}

void RestoreEpisode(CheckpointReader* ck, const std::string& key, const ScenarioSource& source,
                    SensingEnv* env, Dispatcher* dispatcher, std::unique_ptr<DayScenario>* day) {
  if (!ck->Has(key))
    throw UsageError("the checkpoint has no state for " + key +
                     " (written by an older tsrl, or with another num_envs); train into another "
                     "--out");
  const std::string bytes = ck->Bytes(key);
  ByteReader in(bytes, "checkpoint " + key);
  const Date date{in.Get<int32_t>()};
  const uint64_t seed = in.Get<uint64_t>();
  *day = std::make_unique<DayScenario>(source.Make(date, seed));
  env->LoadState(**day, &in);
  if (dispatcher) {
    dispatcher->Reset(seed);
    dispatcher->LoadState(&in);
  }
  if (!in.done()) in.Fail();
}

void SaveDoubles(CheckpointWriter* ck, const std::string& key, const std::vector<double>& values) {
  ByteWriter out;
  out.PutVector(values);
  ck->Bytes(key, out.bytes());
}

std::vector<double> RestoreDoubles(CheckpointReader* ck, const std::string& key, size_t size) {
  const std::string bytes = ck->Bytes(key);
  ByteReader in(bytes, "checkpoint " + key);
  std::vector<double> values = in.GetVector<double>();
  if (values.size() != size) in.Fail();
  return values;
}

int InjectedUpdateInterrupt() {
  static const int update = [] {
    auto arg = InjectedFault("interrupt-after-update");
    return arg ? std::stoi(*arg) : -1;
  }();
  return update;
}

std::vector<std::string> ValColumns(const std::vector<std::string>& extra,
                                    const std::string& reference) {
  std::vector<std::string> columns = {"update",        "step",         "profit",
                                      "delta_vs_best", "delta_ci_low", "delta_ci_high"};
  columns.insert(columns.end(), extra.begin(), extra.end());
  columns.insert(columns.end(), {"delta_vs_start", "start_ci_low", "start_ci_high"});
  if (!reference.empty())
    columns.insert(columns.end(),
                   {"delta_vs_" + reference, reference + "_ci_low", reference + "_ci_high"});
  columns.push_back("best");
  return columns;
}

void AddPairedDelta(const PairedDelta& d, CsvLine* row) {
  row->AddFixed(d.relative(), 6).AddFixed(d.relative_low(), 6).AddFixed(d.relative_high(), 6);
}

CsvLine ValRow(int update, int64_t step, double profit, const PairedDelta& d, bool has_best) {
  CsvLine row;
  row.Add(update).Add(step).AddFixed(profit, 2);
  if (has_best)
    AddPairedDelta(d, &row);
  else
    row.Add("").Add("").Add("");
  return row;
}

std::vector<std::string> CurveColumns(const std::vector<std::string>& extra) {
  std::vector<std::string> columns = {
      "step",     "episode_return", "policy_loss",   "value_loss", "entropy", "approx_kl",
      "clipfrac", "explained_var",  "energy_per_km", "late_rate",  "sps"};
  columns.insert(columns.end(), extra.begin(), extra.end());
  columns.insert(columns.end(), {"grad_norm", "adv_mean", "adv_std", "return_mean", "return_std",
                                 "value_mean", "value_std", "reward_std", "lr", "ratio_dev0",
                                 "grad_cosine", "epochs", "critic_only", "kl_anchor", "logp_dev"});
  return columns;
}

void AddDiagnostics(const PpoStats& st, double reward_std, CsvLine* row) {
  row->AddFixed(st.grad_norm, 5)
      .AddFixed(st.adv_mean, 5)
      .AddFixed(st.adv_std, 5)
      .AddFixed(st.return_mean, 5)
      .AddFixed(st.return_std, 5)
      .AddFixed(st.value_mean, 5)
      .AddFixed(st.value_std, 5)
      .AddFixed(reward_std, 5)
      .AddFixed(st.lr, 8)
      .AddFixed(st.first_ratio_max_deviation, 7)
      .AddFixedOrEmpty(st.grad_cosine, 5)
      .Add(st.epochs_run)
      .Add(st.critic_only ? 1 : 0)
      .AddFixedOrEmpty(st.kl_anchor, 7)
      .AddFixedOrEmpty(st.logp_dev, 7);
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

SelectionStep SelectCandidate(const std::vector<double>& profits, double profit, SelectRule rule,
                              std::vector<double>* kept_profits, TrainingProgress* progress) {
  SelectionStep step;
  step.had_kept = !kept_profits->empty();
  step.vs_kept = ComparePaired(step.had_kept ? *kept_profits : profits, profits);
  step.keep = !step.had_kept || Improves(step.vs_kept, rule);
  if (step.keep) {
    *kept_profits = profits;
    progress->best_score = profit;
    progress->best_update = progress->updates;
  }
  return step;
}

namespace {
std::atomic<PhaseClock::MarkObserver> mark_observer{nullptr};
}  // namespace

PhaseClock::PhaseClock() : last_(std::chrono::steady_clock::now()) {}

void PhaseClock::SetMarkObserver(MarkObserver observer) { mark_observer = observer; }

void PhaseClock::Mark(std::string_view phase) {
  if (MarkObserver observer = mark_observer.load()) observer(phase);
  const auto now = std::chrono::steady_clock::now();
  const double seconds = std::chrono::duration<double>(now - last_).count();
  last_ = now;
  for (auto& [name, total] : phases_)
    if (name == phase) {
      total += seconds;
      return;
    }
  phases_.emplace_back(phase, seconds);
}

double PhaseClock::total_seconds() const {
  double total = 0;
  for (const auto& [name, seconds] : phases_) total += seconds;
  return total;
}

std::string PhaseClock::Csv() const {
  const double total = std::max(1e-12, total_seconds());
  std::string csv = CsvHeader({"phase", "seconds", "share"});
  for (const auto& [name, seconds] : phases_)
    csv += CsvLine().Add(name).AddFixed(seconds, 3).AddFixed(seconds / total, 4).Finish();
  return csv;
}

std::string PhaseClock::Shares() const {
  const double total = std::max(1e-12, total_seconds());
  std::vector<std::string> parts;
  for (const auto& [name, seconds] : phases_)
    parts.push_back(fmt::format("{} {:.0f} %", name, 100 * seconds / total));
  return Join(parts, ", ");
}

}  // namespace tsrl
