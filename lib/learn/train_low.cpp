#include "learn/train_low.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>

#include "core/eval/episode.h"
#include "core/eval/paired.h"
#include "core/eval/speed_tuning.h"
#include "core/infer/low_model.h"
#include "core/infer/weights.h"
#include "core/policy/dispatch_step.h"
#include "core/policy/heuristics.h"
#include "core/policy/learned_speed.h"
#include "core/policy/registry.h"
#include "core/sim/env.h"
#include "core/sim/reward.h"
#include "core/sim/scenario.h"
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/progress.h"
#include "core/util/strings.h"
#include "learn/checkpoint.h"
#include "learn/gae.h"
#include "learn/low_policy.h"
#include "learn/ppo.h"
#include "learn/training_log.h"

namespace tsrl {

namespace {

constexpr int kF = SpeedObservation::kFeatures;

// Exact delivery / return times inside the current micro step, per UAV.
class StepEvents : public EventSink {
 public:
  void Resize(int n) { end_of_carry_.assign(n, -1); }
  void Clear() { std::fill(end_of_carry_.begin(), end_of_carry_.end(), -1.0); }
  void OnEvent(const SimEvent& e) override {
    if ((e.type == EventType::kOrderDelivered || e.type == EventType::kOrderReturned) && e.uav >= 0)
      end_of_carry_[e.uav] = e.t_min;
  }
  double end_of_carry(int uav) const { return end_of_carry_[uav]; }

 private:
  std::vector<double> end_of_carry_;
};

// The value of a UAV-minute in this world (minute_value = auto): what the fleet earns in
// deliveries per minute a UAV is busy, away or charging for the energy it used, with the
// scripted dispatcher at v_max on the first train days.
double MeasureMinuteValue(const ScenarioSource& source, const Config& config,
                          const std::vector<Date>& train_days, int threads) {
  std::vector<Date> days(train_days.begin(),
                         train_days.begin() + std::min<size_t>(5, train_days.size()));
  auto metrics = PlayEpisodes(
      source, config, EpisodeGrid(days, 1),
      [&] {
        ComponentContext ctx;
        ctx.config = &config;
        return Components{MakeDispatcher(config.low.train.dispatcher, ctx),
                          std::make_unique<MaxSpeedController>()};
      },
      threads);
  const double charge = config.uav.charge_kw * 1000 * 60;
  double deliveries = 0, minutes = 0;
  for (const auto& m : metrics) {
    deliveries += m.orders_done;
    minutes += m.flight_min + m.energy_j / charge;
  }
  const double value = minutes > 0 ? config.objective.w_o * deliveries / minutes : 0;
  log::Info(
      "a UAV-minute is worth {:.3f} cents ({:.1f} deliveries/day over {:.0f} busy "
      "UAV-minutes/day, {} at v_max on {} train days)",
      value, deliveries / days.size(), minutes / days.size(), config.low.train.dispatcher,
      days.size());
  return value;
}

struct LowEnv {
  std::unique_ptr<SensingEnv> env;
  std::unique_ptr<Dispatcher> dispatcher;
  std::unique_ptr<DayScenario> day;
  DispatchObservation obs;
  SpeedObservation speed_obs;
  StepEvents events;
  std::vector<double> airspeed;
  std::vector<BeforeStep> before;
};

// What a validation measures, means per episode, and the per-episode profits for pairing.
struct ValScore {
  std::vector<double> profits;
  double profit = 0, energy_kwh = 0, orders_on_time = 0, orders_done = 0, forced = 0;
};

ValScore Summarise(const std::vector<EpisodeMetrics>& metrics) {
  ValScore v;
  v.profits = Profits(metrics);
  for (const auto& m : metrics) {
    v.profit += m.profit;
    v.energy_kwh += m.energy_j / 3.6e6;
    v.orders_done += m.orders_done;
    v.orders_on_time += m.orders_done - m.orders_late;
    v.forced += m.forced_returns;
  }
  const double n = std::max<size_t>(1, metrics.size());
  v.profit /= n;
  v.energy_kwh /= n;
  v.orders_done /= n;
  v.orders_on_time /= n;
  v.forced /= n;
  return v;
}

// Plays the validation episodes with the scripted dispatcher and the deterministic policy, or
// a constant controller when `model` is null (`fraction` of v_max).
ValScore Validate(const ScenarioSource& source, const Config& config,
                  const std::vector<EpisodeKey>& episodes, const LowModel* model, int threads,
                  double fraction = 1.0) {
  return Summarise(PlayEpisodes(
      source, config, episodes,
      [&] {
        ComponentContext ctx;
        ctx.config = &config;
        Components c;
        c.dispatcher = MakeDispatcher(config.low.train.dispatcher, ctx);
        if (model)
          c.speed = std::make_unique<LearnedSpeedController>(*model);
        else
          c.speed = std::make_unique<ConstantSpeedController>(fraction);
        return c;
      },
      threads));
}

// The initial weights depend only on the training seed (torch's generator is process-global).
LowPolicy MakeLowPolicy(const Config& c) {
  torch::manual_seed(DeriveSeed(c.low.train.seed, {HashString("low-init")}) & 0x7fffffffffffull);
  return LowPolicy(kF, c.low.hidden, c.low.train.init_log_std);
}

class LowTrainer {
 public:
  LowTrainer(const TrainLowOptions& opt)
      : opt_(opt),
        config_(opt.config),
        source_(ScenarioSource::FromCityFolder(opt.config, opt.data_dir)),
        policy_(MakeLowPolicy(opt.config)),
        ppo_(opt.config.low.ppo, policy_->parameters(), opt.config.low.train.seed),
        norm_(kF),
        scaler_(opt.config.low.train.num_envs * opt.config.uav.count, opt.config.low.ppo.gamma),
        rng_(DeriveSeed(opt.config.low.train.seed, {HashString("train-low")})),
        curve_(JoinPath(opt.out_dir, "curve.csv"), CurveColumns()),
        val_(JoinPath(opt.out_dir, "val.csv"),
             ValColumns({"energy_kwh", "orders_on_time", "orders_done", "forced_returns"})) {
    train_days_ = source_.Days(DaySplit::kTrain);
    std::vector<Date> val_days = source_.Days(DaySplit::kVal, config_.low.train.val_days);
    if (train_days_.empty()) throw UsageError(opt.data_dir + " has no train days");
    if (val_days.empty()) val_days = {train_days_.back()};
    val_episodes_ = EpisodeGrid(val_days, config_.low.train.val_seeds);
  }

  TrainingResult Run();

 private:
  // Builds the environments; a fresh run starts each on a random train day, a resumed one
  // restores them from the checkpoint (restore_from).
  void SetUpEnvs(CheckpointReader* restore_from);
  void ResetEnv(int e);
  int CollectRollout();  // returns rows
  // Flights of env e still waiting for a successor bootstrap from their current observation.
  void BootstrapOpenFlights(int e);
  PpoStats Update(int rows);
  void SyncActor();
  void SaveCheckpoint();
  void LoadCheckpoint(CheckpointReader* ck);
  void WriteCurve();
  void ExportTo(const std::string& file);
  // The best constant airspeed on the validation episodes becomes the policy's starting mean.
  void StartAtBestConstant();
  // Validates the current policy, keeps it when it beats the best so far (paired), and
  // records the comparison in val.csv.
  void ValidateAndSelect(const LowModelInfo& info);

  const TrainLowOptions& opt_;
  Config config_;
  ScenarioSource source_;
  std::vector<Date> train_days_;
  std::vector<EpisodeKey> val_episodes_;
  MicroPrices prices_;
  LowPolicy policy_;
  Ppo ppo_;
  RunningMeanStd norm_;
  RewardScaler scaler_;
  Rng rng_;
  std::unique_ptr<LowModel> actor_;  // the torch-free copy used for acting
  std::vector<LowEnv> envs_;

  // Rollout storage (rows = transitions).
  std::vector<float> obs_, act_, rew_;
  std::vector<uint8_t> term_;
  std::vector<int> next_, agent_;
  std::vector<int> open_row_;  // per agent: its last transition still waiting for a successor
  std::vector<int> boot_row_;  // rows bootstrapped from boot_obs_
  std::vector<float> boot_obs_;
  std::vector<double> flight_return_;  // per agent, raw, for episode_return

  // Counters and statistics (checkpointed where they matter).
  TrainingProgress progress_;
  std::vector<double> best_profits_;  // the selected policy's validation profits, per episode
  double init_fraction_ = 0;          // the best-constant start, 0 for center
  double plan_fraction_ = 0;          // the airspeed routes are planned at (docs/model.md §9)
  double sum_energy_j_ = 0, sum_km_ = 0;
  int deliveries_ = 0, late_deliveries_ = 0;
  double returns_sum_ = 0;
  int returns_n_ = 0;
  TrainingTable curve_, val_;
};

void LowTrainer::SetUpEnvs(CheckpointReader* restore_from) {
  const int n = config_.low.train.num_envs;
  envs_.resize(n);
  open_row_.assign(size_t(n) * config_.uav.count, -1);
  flight_return_.assign(size_t(n) * config_.uav.count, 0);
  for (int e = 0; e < n; ++e) {
    LowEnv& slot = envs_[e];
    slot.env = std::make_unique<SensingEnv>(config_);
    ComponentContext ctx;
    ctx.config = &config_;
    slot.dispatcher = MakeDispatcher(config_.low.train.dispatcher, ctx);
    slot.events.Resize(config_.uav.count);
    slot.env->set_event_sink(&slot.events);
    slot.env->set_planning_airspeed(plan_fraction_ * slot.env->max_airspeed_mpm());
    slot.speed_obs.Reserve(config_.uav.count);
    slot.airspeed.assign(config_.uav.count, 0);
    slot.before.assign(config_.uav.count, {});
    if (restore_from)
      RestoreEpisode(restore_from, "env" + std::to_string(e), source_, slot.env.get(),
                     slot.dispatcher.get(), &slot.day);
    else
      ResetEnv(e);
  }
  if (restore_from) {
    flight_return_ = RestoreDoubles(restore_from, "flight_return", flight_return_.size());
    scaler_.set_returns(RestoreDoubles(restore_from, "reward_returns", scaler_.returns().size()));
  }
}

void LowTrainer::ResetEnv(int e) {
  LowEnv& slot = envs_[e];
  Date date = train_days_[rng_.UniformInt(train_days_.size())];
  uint64_t seed = rng_.UniformInt(1u << 30);
  slot.day = std::make_unique<DayScenario>(source_.Make(date, seed));
  slot.env->Reset(*slot.day);
  slot.dispatcher->Reset(seed);
}

void LowTrainer::BootstrapOpenFlights(int e) {
  LowEnv& s = envs_[e];
  s.env->BuildSpeedObservation(&s.speed_obs);
  for (int r = 0; r < s.speed_obs.rows; ++r) {
    const int agent = e * config_.uav.count + s.speed_obs.uav[r];
    if (open_row_[agent] < 0) continue;
    boot_row_.push_back(open_row_[agent]);
    boot_obs_.insert(boot_obs_.end(), s.speed_obs.features.begin() + size_t(r) * kF,
                     s.speed_obs.features.begin() + size_t(r + 1) * kF);
  }
}

int LowTrainer::CollectRollout() {
  const int target = config_.low.ppo.rollout;
  const int n_uavs = config_.uav.count;
  obs_.clear();
  act_.clear();
  rew_.clear();
  term_.clear();
  next_.clear();
  agent_.clear();
  boot_row_.clear();
  boot_obs_.clear();
  std::fill(open_row_.begin(), open_row_.end(), -1);
  const double sigma = std::exp(actor_->log_std());
  const double min_fraction = config_.low.min_speed_fraction;
  std::vector<float> raw;
  std::vector<int> step_rows;  // rows created this micro step, in env order

  while (static_cast<int>(obs_.size() / kF) < target) {
    CheckInterrupt();
    // Decisions and observations of every environment.
    raw.clear();
    step_rows.clear();
    std::vector<std::pair<int, int>> who;  // (env, uav) per new row
    for (size_t e = 0; e < envs_.size(); ++e) {
      LowEnv& s = envs_[e];
      if (s.env->at_macro_step()) PlayDispatchStep(*s.env, *s.dispatcher, &s.obs);
      s.env->BuildSpeedObservation(&s.speed_obs);
      raw.insert(raw.end(), s.speed_obs.features.begin(), s.speed_obs.features.end());
      for (int r = 0; r < s.speed_obs.rows; ++r)
        who.push_back({static_cast<int>(e), s.speed_obs.uav[r]});
    }
    const int rows = static_cast<int>(who.size());
    norm_.Update(raw.data(), rows);
    std::vector<float> normalized = raw;
    norm_.Normalize(normalized.data(), rows);
    const float* means = actor_->MeansOfNormalized(normalized.data(), rows);
    const int base = static_cast<int>(obs_.size() / kF);
    for (int k = 0; k < rows; ++k) {
      auto [e, i] = who[k];
      LowEnv& s = envs_[e];
      const int agent = e * n_uavs + i;
      const int row = base + k;
      if (open_row_[agent] >= 0) next_[open_row_[agent]] = row;
      const double u = means[k] + sigma * rng_.Normal();
      double fraction = LowActionToFraction(u, min_fraction);
      if (config_.low.safety_cap)
        fraction = CapFraction(fraction, raw[size_t(k) * kF + SpeedObservation::kMarginAtMax],
                               plan_fraction_);
      s.airspeed[i] = fraction * s.env->max_airspeed_mpm();
      obs_.insert(obs_.end(), normalized.begin() + size_t(k) * kF,
                  normalized.begin() + size_t(k + 1) * kF);
      act_.push_back(static_cast<float>(u));
      rew_.push_back(0.f);
      term_.push_back(0);
      next_.push_back(-1);
      agent_.push_back(agent);
      int o = s.env->uav_carried_order(i);
      s.before[i] = {o >= 0 ? s.day->orders[o].deadline_min : -1.0, s.env->uav_stranded(i),
                     double(s.env->pending_orders()) / s.env->num_uavs()};
    }
    // Step every environment, then score each new row.
    for (auto& s : envs_) {
      s.events.Clear();
      s.env->MicroStep(s.airspeed);
      std::fill(s.airspeed.begin(), s.airspeed.end(), 0.0);
    }
    for (int k = 0; k < rows; ++k) {
      auto [e, i] = who[k];
      LowEnv& s = envs_[e];
      const SensingEnv& env = *s.env;
      const int agent = e * n_uavs + i;
      const int row = base + k;
      const double t0 = env.now() - config_.sim.micro_step_min;
      const double reward = MicroReward(prices_, env, i, s.before[i], t0, s.events.end_of_carry(i));
      if (!std::isfinite(reward))
        throw RuntimeError("non-finite micro reward for UAV " + std::to_string(i) + " on " +
                           FormatIsoDate(s.day->date) + " at minute " + FormatDouble(env.now()));
      const bool terminal = env.uav_route(i).empty() || env.uav_stranded(i);
      const UavStepStats& st = env.uav_step(i);
      sum_energy_j_ += st.energy_j;
      sum_km_ += st.distance_m / 1000;
      deliveries_ += st.delivered;
      late_deliveries_ += st.delivered_late;
      flight_return_[agent] += reward;
      rew_[row] = config_.low.ppo.normalize_rewards ? scaler_.Scale(agent, reward, terminal)
                                                    : static_cast<float>(reward);
      term_[row] = terminal;
      open_row_[agent] = terminal ? -1 : row;
      if (terminal) {
        returns_sum_ += flight_return_[agent];
        ++returns_n_;
        flight_return_[agent] = 0;
      }
    }
    progress_.steps += rows;
    // Days that ended: bootstrap the flights still in the air, start a new day.
    for (size_t e = 0; e < envs_.size(); ++e) {
      if (!envs_[e].env->done()) continue;
      BootstrapOpenFlights(static_cast<int>(e));
      for (int i = 0; i < n_uavs; ++i) {
        open_row_[e * n_uavs + i] = -1;
        flight_return_[e * n_uavs + i] = 0;
      }
      ResetEnv(static_cast<int>(e));
    }
  }
  // Rollout boundary: flights still open bootstrap from their next observation.
  for (size_t e = 0; e < envs_.size(); ++e) BootstrapOpenFlights(static_cast<int>(e));
  norm_.Normalize(boot_obs_.data(), static_cast<int>(boot_row_.size()));
  return static_cast<int>(obs_.size() / kF);
}

PpoStats LowTrainer::Update(int rows) {
  auto obs = torch::from_blob(obs_.data(), {rows, kF}, torch::kFloat32);
  auto act = torch::from_blob(act_.data(), {rows, 1}, torch::kFloat32);
  EvaluateFn evaluate = [&](const torch::Tensor& index) {
    return policy_->Evaluate(obs.index_select(0, index), act.index_select(0, index));
  };
  AdvantageFn advantages = [&](const std::vector<float>& values, std::vector<float>* adv,
                               std::vector<float>* ret) {
    GaeInput in;
    in.rewards = rew_;
    in.values = values;
    in.terminal = term_;
    in.next_index = next_;
    in.next_values.assign(rows, 0.f);
    if (!boot_row_.empty()) {
      torch::NoGradGuard no_grad;
      auto boot = torch::from_blob(boot_obs_.data(), {static_cast<int64_t>(boot_row_.size()), kF},
                                   torch::kFloat32);
      auto v = policy_->Value(boot).contiguous();
      for (size_t k = 0; k < boot_row_.size(); ++k)
        in.next_values[boot_row_[k]] = v.data_ptr<float>()[k];
    }
    ComputeGae(in, config_.low.ppo.gamma, config_.low.ppo.gae_lambda, adv, ret);
  };
  double progress = double(progress_.steps) / double(config_.low.train.total_steps);
  return ppo_.Update(rows, evaluate, advantages, progress);
}

void LowTrainer::ExportTo(const std::string& file) {
  WeightFile w;
  ExportLowPolicy(policy_, norm_, &w);
  w.Save(file);
}

void LowTrainer::SyncActor() {
  WeightFile w;
  ExportLowPolicy(policy_, norm_, &w);
  LowModelInfo info{kF, config_.low.hidden, config_.low.min_speed_fraction, plan_fraction_,
                    config_.low.safety_cap};
  actor_ = std::make_unique<LowModel>(LowModel::FromWeights(w, info));
}

void LowTrainer::SaveCheckpoint() {
  CheckpointWriter ck;
  ck.Module("policy", *policy_);
  ck.Normalizer("obs_norm", norm_);
  ck.Normalizer("reward_norm", scaler_.stats());
  SaveTrainingState(&ck, ppo_, rng_, progress_);
  for (size_t e = 0; e < envs_.size(); ++e)
    SaveEpisode(&ck, "env" + std::to_string(e), *envs_[e].env, envs_[e].dispatcher.get());
  SaveDoubles(&ck, "flight_return", flight_return_);
  SaveDoubles(&ck, "reward_returns", scaler_.returns());
  SaveDoubles(&ck, "best_val_profits", best_profits_);
  SaveDoubles(&ck, "init_fraction", {init_fraction_});
  ck.Save(CheckpointPath(opt_.out_dir));
}

void LowTrainer::LoadCheckpoint(CheckpointReader* ck) {
  ck->Module("policy", *policy_);
  ck->Normalizer("obs_norm", &norm_);
  ck->Normalizer("reward_norm", &scaler_.stats());
  LoadTrainingState(ck, &ppo_, &rng_, &progress_);
  best_profits_ = RestoreDoubles(ck, "best_val_profits", val_episodes_.size());
  init_fraction_ = RestoreDoubles(ck, "init_fraction", 1)[0];
  curve_.Reload();
  val_.Reload();
}

void LowTrainer::StartAtBestConstant() {
  SpeedComparison cmp =
      CompareConstantSpeeds(source_, config_, config_.low.train.dispatcher,
                            config_.low.train.init_fractions, val_episodes_, opt_.run.threads);
  std::string csv = CsvHeader(
      {"fraction", "profit_mean", "delta_vs_max", "delta_ci_low", "delta_ci_high", "chosen"});
  for (size_t k = 0; k < cmp.candidates.size(); ++k) {
    const SpeedCandidate& c = cmp.candidates[k];
    const PairedDelta& d = c.vs_max;
    csv += CsvLine()
               .Add(c.fraction)
               .AddFixed(Mean(c.profits), 2)
               .AddFixed(d.relative(), 6)
               .AddFixed(d.relative_low(), 6)
               .AddFixed(d.relative_high(), 6)
               .Add(k == cmp.best ? 1 : 0)
               .Finish();
  }
  WriteFileAtomically(JoinPath(opt_.out_dir, "init_speed.csv"), csv);
  init_fraction_ = cmp.candidates[cmp.best].fraction;
  const double mid = (1 + config_.low.min_speed_fraction) / 2,
               half = (1 - config_.low.min_speed_fraction) / 2;
  const double u = std::clamp((init_fraction_ - mid) / half, -1.0, 1.0);
  {
    torch::NoGradGuard no_grad;
    policy_->a2->bias.fill_(u);
  }
  log::Info("starting at the best constant airspeed on validation, {} v_max (init_speed.csv)",
            FormatFixed(init_fraction_, 2));
}

void LowTrainer::ValidateAndSelect(const LowModelInfo& info) {
  ValScore v = Validate(source_, config_, val_episodes_, actor_.get(), opt_.run.threads);
  const SelectionStep selection =
      SelectCandidate(v.profits, v.profit, config_.low.train.select, &best_profits_, &progress_);
  const PairedDelta& d = selection.vs_kept;
  const bool best = selection.keep;
  log::Debug(
      "validation at update {}: profit {:.0f}, {} vs the best so far, energy {:.2f} "
      "kWh/day{}",
      progress_.updates, v.profit, FormatRelative(d), v.energy_kwh, best ? " (best)" : "");
  CsvLine row = ValRow(progress_.updates, progress_.steps, v.profit, d, selection.had_kept);
  if (best) {
    ExportTo(JoinPath(opt_.out_dir, "policy.bin"));
    WriteLowModelInfo(JoinPath(opt_.out_dir, "low.yaml"), info,
                      "selected_update: " + std::to_string(progress_.updates) +
                          "\nselected_step: " + std::to_string(progress_.steps) +
                          "\nval_profit: " + FormatDouble(v.profit) +
                          "\nminute_value: " + FormatDouble(prices_.minute_value) +
                          "\ninit_fraction: " + FormatDouble(init_fraction_) + "\n");
  }
  val_.Append(row.AddFixed(v.energy_kwh, 3)
                  .AddFixed(v.orders_on_time, 2)
                  .AddFixed(v.orders_done, 2)
                  .AddFixed(v.forced, 2)
                  .Add(best ? 1 : 0)
                  .Finish());
}

void LowTrainer::WriteCurve() {
  curve_.Write();
  val_.Write();
}

TrainingResult LowTrainer::Run() {
  auto t_start = std::chrono::steady_clock::now();
  RunInfo run = opt_.run;
  run.seeds["low.train.seed"] = std::to_string(config_.low.train.seed);
  TrainingRun training = OpenTrainingRun(opt_.out_dir, config_, run, opt_.resume);
  RunFolder& folder = *training.folder;
  const bool resumed = training.resumed;
  prices_ = MicroPrices::FromConfig(config_);
  if (prices_.w.profile == LowRewardProfile::kProfit && !config_.low.reward.minute_value)
    prices_.minute_value = MeasureMinuteValue(source_, config_, train_days_, opt_.run.threads);
  std::unique_ptr<CheckpointReader> checkpoint;
  if (resumed) {
    checkpoint = std::make_unique<CheckpointReader>(CheckpointPath(opt_.out_dir));
    LoadCheckpoint(checkpoint.get());
    log::Info("resuming at step {} (update {})", progress_.steps, progress_.updates);
  } else if (config_.low.train.init == LowInit::kBestConstant) {
    StartAtBestConstant();
  }
  // Planned at the starting constant, the starting policy flies exactly as that constant
  // controller does; training only moves away from it where validation says J gains.
  plan_fraction_ = init_fraction_ > 0 && config_.low.train.plan_at_init
                       ? init_fraction_
                       : config_.low.plan_speed_fraction;
  SyncActor();
  SetUpEnvs(checkpoint.get());
  checkpoint.reset();
  LowModelInfo info{kF, config_.low.hidden, config_.low.min_speed_fraction, plan_fraction_,
                    config_.low.safety_cap};
  // The starting policy is the first candidate of model selection: training must beat it.
  if (!resumed) ValidateAndSelect(info);

  // The max-speed reference on the validation episodes, for the summary.
  ValScore reference = Validate(source_, config_, val_episodes_, nullptr, opt_.run.threads);
  Progress progress("train-low", config_.low.train.total_steps, "steps");
  progress.Set(progress_.steps);
  auto window_start = std::chrono::steady_clock::now();
  int64_t window_steps = progress_.steps;
  const int64_t first_step = progress_.steps;
  const int interrupt_after = InjectedUpdateInterrupt();
  while (progress_.steps < config_.low.train.total_steps) {
    int rows = CollectRollout();
    PpoStats st = Update(rows);
    ++progress_.updates;
    SyncActor();
    if (progress_.updates == interrupt_after) SetInterruptForTesting(SIGINT);
    auto now = std::chrono::steady_clock::now();
    double secs = std::chrono::duration<double>(now - window_start).count();
    double sps = secs > 0 ? double(progress_.steps - window_steps) / secs : 0;
    window_start = now;
    window_steps = progress_.steps;
    double episode_return = returns_n_ ? returns_sum_ / returns_n_ : 0;
    double energy_per_km = sum_km_ > 0 ? sum_energy_j_ / sum_km_ : 0;
    curve_.Append(CurveRow(progress_.steps, episode_return, st, energy_per_km,
                           deliveries_ ? double(late_deliveries_) / deliveries_ : 0, sps)
                      .Finish());
    returns_sum_ = 0;
    returns_n_ = 0;
    sum_energy_j_ = sum_km_ = 0;
    deliveries_ = late_deliveries_ = 0;
    progress.Set(progress_.steps);
    char note[160];
    std::snprintf(note, sizeof note, "flight return %.2f  J/m %.1f  %.0f transitions/s",
                  episode_return, energy_per_km / 1000, sps);
    progress.SetNote(note);

    const bool last = progress_.steps >= config_.low.train.total_steps;
    if (progress_.updates % config_.low.train.eval_every == 0 || last) ValidateAndSelect(info);
    if (progress_.updates % config_.low.train.checkpoint_every == 0 || last) {
      WriteCurve();
      SaveCheckpoint();
      log::Debug("checkpoint at update {} (step {})", progress_.updates, progress_.steps);
    }
  }
  progress.Finish();
  WriteCurve();
  ExportTo(JoinPath(opt_.out_dir, "last_policy.bin"));
  LowModel best = LowModel::Load(opt_.out_dir);
  ValScore learned = Validate(source_, config_, val_episodes_, &best, opt_.run.threads);
  PairedDelta vs_max = ComparePaired(reference.profits, learned.profits);

  TrainingResult result = FinishedRun(progress_, first_step, t_start);
  char buf[1400];
  std::snprintf(buf, sizeof buf,
                "train-low: %lld UAV transitions, %d updates in %.0f s (%.0f transitions/s)%s; "
                "best on val at update %d\n"
                "validation (%zu episodes, dispatcher %s)   max speed    learned\n"
                "  energy (kWh/day)                        %10.1f %10.1f  (%+.1f%%)\n"
                "  orders delivered on time / day          %10.1f %10.1f  (%+.1f%%)\n"
                "  orders delivered / day                  %10.1f %10.1f\n"
                "  forced returns / day                    %10.1f %10.1f\n"
                "  profit J (cents/day)                    %10.0f %10.0f  (%s, paired)\n",
                static_cast<long long>(progress_.steps), progress_.updates, result.seconds,
                result.samples_per_s, resumed ? " (resumed)" : "", progress_.best_update,
                val_episodes_.size(), config_.low.train.dispatcher.c_str(), reference.energy_kwh,
                learned.energy_kwh,
                100 * (learned.energy_kwh / std::max(1e-9, reference.energy_kwh) - 1),
                reference.orders_on_time, learned.orders_on_time,
                100 * (learned.orders_on_time / std::max(1e-9, reference.orders_on_time) - 1),
                reference.orders_done, learned.orders_done, reference.forced, learned.forced,
                reference.profit, learned.profit, FormatRelative(vs_max).c_str());
  result.summary = buf;
  folder.Complete({{"steps", std::to_string(progress_.steps)},
                   {"updates", std::to_string(progress_.updates)},
                   {"best_update", std::to_string(progress_.best_update)},
                   {"minute_value", FormatDouble(prices_.minute_value)},
                   {"seconds", FormatFixed(result.seconds, 1)}});
  return result;
}

}  // namespace

TrainingResult RunTrainLow(const TrainLowOptions& options) {
  if (options.data_dir.empty()) throw UsageError("train-low needs --data DIR (a city folder)");
  if (options.out_dir.empty()) throw UsageError("train-low needs --out DIR");
  LowTrainer trainer(options);
  return trainer.Run();
}

}  // namespace tsrl
