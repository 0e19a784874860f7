#include "learn/ppo_run.h"

#include <fmt/format.h>

#include <cmath>
#include <csignal>

#include "core/eval/paired.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/progress.h"
#include "core/util/strings.h"
#include "learn/gae.h"

namespace tsrl {

void SeedNetworkInit(uint64_t seed, const char* stream) {
  torch::manual_seed(DeriveSeed(seed, {HashString(stream)}) & 0x7fffffffffffull);
}

PpoRun::PpoRun(const Config& config, StageSpec spec, RunPlace place)
    : config_(config),
      spec_(std::move(spec)),
      place_(std::move(place)),
      source_(ScenarioSource::FromCityFolder(config_, place_.data_dir)),
      transitions_(spec_.agents, spec_.ppo.gamma, spec_.discounted),
      scaler_(spec_.agents, spec_.ppo.gamma),
      rng_(DeriveSeed(spec_.seed, {HashString(spec_.command)})),
      curve_(JoinPath(place_.out_dir, "curve.csv"), CurveColumns(spec_.curve_columns)),
      val_(JoinPath(place_.out_dir, "val.csv"), ValColumns(
                                                    [&] {
                                                      std::vector<std::string> names;
                                                      for (const ValColumn& c : spec_.val_columns)
                                                        names.push_back(c.name);
                                                      return names;
                                                    }(),
                                                    spec_.reference)) {
  train_days_ = source_.Days(DaySplit::kTrain);
  std::vector<Date> val_days = source_.Days(DaySplit::kVal, spec_.val_days);
  if (train_days_.empty()) throw UsageError(place_.data_dir + " has no train days");
  if (val_days.empty()) val_days = {train_days_.back()};
  val_episodes_ = EpisodeGrid(val_days, spec_.val_seeds);
}

std::unique_ptr<DayScenario> PpoRun::DrawTrainDay(Rng* rng) const {
  const Date date = train_days_[rng->UniformInt(train_days_.size())];
  const uint64_t seed = rng->UniformInt(1u << 30);
  return std::make_unique<DayScenario>(source_.Make(date, seed));
}

float PpoRun::ScaleReward(int agent, double reward, bool terminal) {
  return spec_.ppo.normalize_rewards ? scaler_.Scale(agent, reward, terminal)
                                     : static_cast<float>(reward);
}

PpoStats PpoRun::Update(int rows) {
  EvaluateFn evaluate = Evaluator(rows);
  AdvantageFn advantages = [&](const std::vector<float>& values, std::vector<float>* adv,
                               std::vector<float>* ret) {
    std::vector<float> boot;
    if (transitions_.bootstraps() > 0) boot = BootstrapValues();
    ComputeGae(transitions_.ForGae(values, boot), spec_.ppo.gamma, spec_.ppo.gae_lambda, adv, ret);
    ReplaceAdvantages(adv);
  };
  return ppo_->Update(rows, evaluate, advantages,
                      {double(progress_.steps) / double(spec_.total_steps), progress_.updates},
                      CollectedLogProbs());
}

Validation PpoRun::Summarise(const std::vector<EpisodeMetrics>& metrics) const {
  Validation v;
  v.profits = Profits(metrics);
  v.columns.assign(spec_.val_columns.size(), 0.0);
  for (const EpisodeMetrics& m : metrics) {
    v.profit += m.profit;
    for (size_t c = 0; c < spec_.val_columns.size(); ++c)
      v.columns[c] += spec_.val_columns[c].value(m);
  }
  const double n = std::max<size_t>(1, metrics.size());
  v.profit /= n;
  for (double& c : v.columns) c /= n;
  return v;
}

void PpoRun::ValidateAndSelect() {
  const Validation v = Summarise(PlayValidation());
  const SelectionStep selection =
      SelectCandidate(v.profits, v.profit, spec_.select, &best_profits_, &progress_);
  std::string columns;
  for (size_t c = 0; c < v.columns.size(); ++c)
    columns += fmt::format(", {} {:.{}f}", spec_.val_columns[c].name, v.columns[c],
                           spec_.val_columns[c].decimals);
  log::Debug("validation at update {}: profit {:.0f}, {} vs the best so far{}{}", progress_.updates,
             v.profit, FormatRelative(selection.vs_kept), columns, selection.keep ? " (best)" : "");
  CsvLine row =
      ValRow(progress_.updates, progress_.steps, v.profit, selection.vs_kept, selection.had_kept);
  if (selection.keep) KeepPolicy(v);
  for (size_t c = 0; c < v.columns.size(); ++c)
    row.AddFixed(v.columns[c], spec_.val_columns[c].decimals);
  // Against the start and the reference too: the kept policy's Δ alone hides how far the
  // chain of kept candidates has come, and whether it has passed the method it was cloned from.
  if (start_profits_.empty()) start_profits_ = v.profits;
  AddPairedDelta(ComparePaired(start_profits_, v.profits), &row);
  if (!spec_.reference.empty()) {
    if (reference_profits_.empty()) reference_profits_ = Profits(PlayReference());
    AddPairedDelta(ComparePaired(reference_profits_, v.profits), &row);
  }
  val_.Append(row.Add(selection.keep ? 1 : 0).Finish());
}

void PpoRun::AppendCurveRow(const PpoStats& stats, double samples_per_s, Progress* bar) {
  const CurveWindow w = TakeCurveWindow();
  CsvLine row = CurveRow(progress_.steps, w.episode_return, stats, w.energy_per_km, w.late_rate,
                         samples_per_s);
  for (const auto& [value, decimals] : w.columns) row.AddFixed(value, decimals);
  // The std the rewards were divided by (1 when they are not scaled).
  const double reward_var = scaler_.stats().var().empty() ? 1 : scaler_.stats().var()[0];
  AddDiagnostics(stats, spec_.ppo.normalize_rewards ? std::sqrt(reward_var) : 1.0, &row);
  curve_.Append(row.Finish());
  bar->Set(progress_.steps);
  if (!w.note.empty())
    bar->SetNote(fmt::format("{}  {:.0f} {}/s", w.note, samples_per_s, spec_.unit));
}

void PpoRun::SaveCheckpoint() {
  CheckpointWriter ck;
  ck.Module(network_key(), network());
  ck.Normalizer("reward_norm", scaler_.stats());
  SaveDoubles(&ck, "reward_returns", scaler_.returns());
  SaveTrainingState(&ck, *ppo_, rng_, progress_);
  SaveDoubles(&ck, "best_val_profits", best_profits_);
  SaveDoubles(&ck, "start_val_profits", start_profits_);
  SaveIdentity(&ck, identity_);
  Save(&ck);
  ck.Save(CheckpointPath(place_.out_dir));
}

void PpoRun::SaveProgress() {
  curve_.Write();
  val_.Write();
  SaveCheckpoint();
  log::Debug("checkpoint at update {} (step {})", progress_.updates, progress_.steps);
  clock_.Mark("checkpoint");
}

RunIdentity PpoRun::FullIdentity() const {
  RunIdentity identity = Identity();
  identity["data"] = FilesFingerprint(place_.data_dir, {"orders.csv", "days.csv", "weather.csv"});
  return identity;
}

void PpoRun::RestoreCheckpoint(CheckpointReader& ck) {
  ck.Module(network_key(), network());
  ck.Normalizer("reward_norm", &scaler_.stats());
  scaler_.set_returns(RestoreDoubles(&ck, "reward_returns", scaler_.returns().size()));
  LoadTrainingState(&ck, &*ppo_, &rng_, &progress_);
  best_profits_ = RestoreDoubles(&ck, "best_val_profits", val_episodes_.size());
  start_profits_ = RestoreDoubles(&ck, "start_val_profits", val_episodes_.size());
  Restore(ck);
  Sync();
  SetUpEnvs(&ck);
  curve_.Reload();
  val_.Reload();
}

TrainingResult PpoRun::Run() {
  const auto t_start = std::chrono::steady_clock::now();
  RunInfo run = place_.run;
  run.seeds[spec_.seed_key] = std::to_string(spec_.seed);
  RequireOwnFolder(place_.out_dir, spec_.command);
  FolderLock lock(place_.out_dir, spec_.command);
  const RunIdentity identity = FullIdentity();
  const bool resumed = ContinuesCheckpoint(place_.out_dir, config_, identity, place_.resume);
  const std::string threads_before = ManifestValue(place_.out_dir, "", "threads");
  if (resumed && !threads_before.empty() && threads_before != std::to_string(threads()))
    log::Warn(
        "--resume with --threads {} where the run began with {}: the result may differ in "
        "the last digits from an uninterrupted run (docs/running.md §9)",
        threads(), threads_before);
  ppo_.emplace(spec_.ppo, network().parameters(), spec_.seed);
  ppo_->set_phase_clock(&clock_);
  // A resumed run restores everything before it touches the folder, so a checkpoint it cannot
  // continue leaves the folder (and its intact model) as it was.
  if (resumed) {
    CheckpointReader checkpoint(CheckpointPath(place_.out_dir));
    RestoreCheckpoint(checkpoint);
  }
  RunFolder folder(place_.out_dir, config_, run, RunFolderOptions::InPlace(resumed),
                   std::move(lock));
  identity_ = identity;
  const int interrupt_after = InjectedUpdateInterrupt();
  if (resumed) {
    log::Info("resuming at step {} (update {})", progress_.steps, progress_.updates);
    clock_.Mark("start");
  } else {
    Start();
    Sync();
    SetUpEnvs(nullptr);
    clock_.Mark("start");
    // The starting policy is the first candidate of model selection: training must beat it.
    ValidateAndSelect();
    clock_.Mark("validation");
    // Kept at once: train-high's start clones SFG, ten minutes for w/o SD at the default
    // budget, and a run interrupted before its first periodic checkpoint would redo it.
    SaveProgress();
    if (interrupt_after == 0) SetInterruptForTesting(SIGINT);
  }

  Progress bar(spec_.command, spec_.total_steps, spec_.unit);
  bar.Resume(progress_.steps);
  const int64_t first_step = progress_.steps;
  while (progress_.steps < spec_.total_steps) {
    const auto t0 = std::chrono::steady_clock::now();
    const int rows = Collect();
    progress_.steps += rows;
    clock_.Mark("collect");
    const PpoStats stats = Update(rows);
    ++progress_.updates;
    clock_.Mark("update");
    Sync();
    clock_.Mark("sync");
    if (progress_.updates == interrupt_after) SetInterruptForTesting(SIGINT);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double sps = secs > 0 ? double(rows) / secs : 0;
    AppendCurveRow(stats, sps, &bar);

    const bool last = progress_.steps >= spec_.total_steps;
    if (progress_.updates % spec_.eval_every == 0 || last) {
      ValidateAndSelect();
      clock_.Mark("validation");
    }
    if (progress_.updates % spec_.checkpoint_every == 0 || last) SaveProgress();
  }
  bar.Finish();
  curve_.Write();
  val_.Write();
  ExportPolicy(JoinPath(place_.out_dir, "last_policy.bin"));
  const std::map<std::string, std::string> confirmed = Confirm();
  if (!confirmed.empty()) clock_.Mark("confirmation");
  TrainingResult result = FinishedRun(progress_, first_step, t_start);
  result.summary = Summary(result, resumed);
  clock_.Mark("summary");
  WriteFileAtomically(JoinPath(place_.out_dir, "timing.csv"), clock_.Csv());
  log::Info("{} time: {}", spec_.command, clock_.Shares());

  std::map<std::string, std::string> facts = ManifestFacts();
  facts.insert(confirmed.begin(), confirmed.end());
  facts["steps"] = std::to_string(progress_.steps);
  facts["updates"] = std::to_string(progress_.updates);
  facts["best_update"] = std::to_string(progress_.best_update);
  facts["seconds"] = FormatFixed(result.seconds, 1);
  folder.Complete(facts);
  return result;
}

}  // namespace tsrl
