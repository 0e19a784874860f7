#include "learn/train_low.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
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
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/strings.h"
#include "learn/low_policy.h"
#include "learn/ppo_run.h"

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

// The scripted dispatcher with `model` (or a constant `fraction` of v_max when null) on the
// validation episodes.
std::vector<EpisodeMetrics> PlayWithController(const ScenarioSource& source, const Config& config,
                                               const std::vector<EpisodeKey>& episodes,
                                               const LowModel* model, int threads,
                                               double fraction = 1.0) {
  return PlayEpisodes(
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
      threads);
}

// The value of a UAV-minute in this world (minute_value = auto): what the fleet earns in
// deliveries per minute a UAV is busy, away or charging for the energy it used, with the
// scripted dispatcher at v_max on the first train days.
double MeasureMinuteValue(const ScenarioSource& source, const Config& config, int threads) {
  std::vector<Date> days = source.Days(DaySplit::kTrain, 5);
  auto metrics = PlayWithController(source, config, EpisodeGrid(days, 1), nullptr, threads);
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

// val.csv's columns beyond profit, in this order.
enum LowValColumn { kEnergyKwh, kOrdersOnTime, kOrdersDone, kForcedReturns };

StageSpec LowSpec(const Config& c) {
  StageSpec s = SpecOf(c.low.train, c.low.ppo, "train-low", "transitions", "low.train.seed");
  s.agents = c.low.train.num_envs * c.uav.count;  // every UAV of every environment is an agent
  s.val_columns = {
      {"energy_kwh", 3, [](const EpisodeMetrics& m) { return m.energy_j / 3.6e6; }},
      {"orders_on_time", 2,
       [](const EpisodeMetrics& m) { return double(m.orders_done - m.orders_late); }},
      {"orders_done", 2, [](const EpisodeMetrics& m) { return double(m.orders_done); }},
      {"forced_returns", 2, [](const EpisodeMetrics& m) { return double(m.forced_returns); }},
  };
  return s;
}

LowPolicy MakeLowPolicy(const Config& c) {
  SeedNetworkInit(c.low.train.seed, "low-init");
  return LowPolicy(kF, c.low.hidden, c.low.train.init_log_std);
}

class LowTrainer : public PpoRun {
 public:
  explicit LowTrainer(const TrainLowOptions& opt)
      : PpoRun(opt.config, LowSpec(opt.config), {opt.data_dir, opt.out_dir, opt.resume, opt.run}),
        policy_(MakeLowPolicy(opt.config)),
        norm_(kF) {}

 private:
  torch::nn::Module& network() override { return *policy_; }
  std::string network_key() const override { return "policy"; }
  void Start() override;
  void Restore(CheckpointReader& ck) override;
  void Save(CheckpointWriter* ck) const override;
  void SetUpEnvs(CheckpointReader* restore_from) override;
  void Sync() override;
  int Collect() override;
  EvaluateFn Evaluator(int rows) override;
  std::vector<float> BootstrapValues() override;
  std::vector<EpisodeMetrics> PlayValidation() override {
    return PlayWithController(source_, config_, val_episodes(), actor_.get(), threads());
  }
  void KeepPolicy(const Validation& v) override;
  void ExportPolicy(const std::string& path) override;
  CurveWindow TakeCurveWindow() override;
  std::string Summary(const TrainingResult& result, bool resumed) override;
  std::map<std::string, std::string> ManifestFacts() const override {
    return {{"minute_value", FormatDouble(prices_.minute_value)}};
  }

  // What both a fresh and a resumed run do first: price the UAV-minute.
  void PriceMinutes();
  // The best constant airspeed on the validation episodes becomes the policy's starting mean.
  void StartAtBestConstant();
  // Planned at the starting constant, the starting policy flies exactly as that constant
  // controller does; training only moves away from it where validation says J gains.
  void SetPlanFraction();
  LowModelInfo Info() const {
    return {kF, config_.low.hidden, config_.low.min_speed_fraction, plan_fraction_,
            config_.low.safety_cap};
  }
  void ResetEnv(int e);
  // Flights of env e still waiting for a successor bootstrap from their current observation.
  void BootstrapOpenFlights(int e);
  // Acts for every UAV in flight of every environment (one batched forward), stores the rows.
  void Act(std::vector<std::pair<int, int>>* who);
  // Steps every environment and scores the rows just stored.
  void StepAndScore(const std::vector<std::pair<int, int>>& who);

  MicroPrices prices_;
  LowPolicy policy_;
  RunningMeanStd norm_;
  std::unique_ptr<LowModel> actor_;  // the torch-free copy used for acting
  std::vector<LowEnv> envs_;
  double init_fraction_ = 0;  // the best-constant start, 0 for center
  double plan_fraction_ = 0;  // the airspeed routes are planned at (docs/model.md §9)

  // The rollout beside the transition store: normalised observations and raw actions per row,
  // the bootstrap states' normalised observations.
  std::vector<float> obs_, act_, boot_obs_;
  std::vector<double> flight_return_;  // per agent, raw, for episode_return

  // The curve's window.
  double sum_energy_j_ = 0, sum_km_ = 0;
  int deliveries_ = 0, late_deliveries_ = 0;
  double returns_sum_ = 0;
  int returns_n_ = 0;
};

void LowTrainer::PriceMinutes() {
  prices_ = MicroPrices::FromConfig(config_);
  if (prices_.w.profile == LowRewardProfile::kProfit && !config_.low.reward.minute_value)
    prices_.minute_value = MeasureMinuteValue(source_, config_, threads());
}

void LowTrainer::SetPlanFraction() {
  plan_fraction_ = init_fraction_ > 0 && config_.low.train.plan_at_init
                       ? init_fraction_
                       : config_.low.plan_speed_fraction;
}

void LowTrainer::Start() {
  PriceMinutes();
  if (config_.low.train.init == LowInit::kBestConstant) StartAtBestConstant();
  SetPlanFraction();
}

void LowTrainer::Restore(CheckpointReader& ck) {
  PriceMinutes();
  ck.Normalizer("obs_norm", &norm_);
  init_fraction_ = RestoreDoubles(&ck, "init_fraction", 1)[0];
  SetPlanFraction();
}

void LowTrainer::Save(CheckpointWriter* ck) const {
  ck->Normalizer("obs_norm", norm_);
  for (size_t e = 0; e < envs_.size(); ++e)
    SaveEpisode(ck, "env" + std::to_string(e), *envs_[e].env, envs_[e].dispatcher.get());
  SaveDoubles(ck, "flight_return", flight_return_);
  SaveDoubles(ck, "init_fraction", {init_fraction_});
}

void LowTrainer::SetUpEnvs(CheckpointReader* restore_from) {
  const int n = config_.low.train.num_envs;
  envs_.resize(n);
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
  if (restore_from)
    flight_return_ = RestoreDoubles(restore_from, "flight_return", flight_return_.size());
}

void LowTrainer::ResetEnv(int e) {
  LowEnv& slot = envs_[e];
  slot.day = DrawTrainDay(&rng());
  slot.env->Reset(*slot.day);
  slot.dispatcher->Reset(slot.day->seed);
}

void LowTrainer::BootstrapOpenFlights(int e) {
  LowEnv& s = envs_[e];
  s.env->BuildSpeedObservation(&s.speed_obs);
  for (int r = 0; r < s.speed_obs.rows; ++r)
    if (transitions().Bootstrap(e * config_.uav.count + s.speed_obs.uav[r]))
      boot_obs_.insert(boot_obs_.end(), s.speed_obs.features.begin() + size_t(r) * kF,
                       s.speed_obs.features.begin() + size_t(r + 1) * kF);
}

void LowTrainer::Act(std::vector<std::pair<int, int>>* who) {
  std::vector<float> raw;
  who->clear();
  for (size_t e = 0; e < envs_.size(); ++e) {
    LowEnv& s = envs_[e];
    if (s.env->at_macro_step()) PlayDispatchStep(*s.env, *s.dispatcher, &s.obs);
    s.env->BuildSpeedObservation(&s.speed_obs);
    raw.insert(raw.end(), s.speed_obs.features.begin(), s.speed_obs.features.end());
    for (int r = 0; r < s.speed_obs.rows; ++r)
      who->push_back({static_cast<int>(e), s.speed_obs.uav[r]});
  }
  const int rows = static_cast<int>(who->size());
  norm_.Update(raw.data(), rows);
  std::vector<float> normalized = raw;
  norm_.Normalize(normalized.data(), rows);
  const float* means = actor_->MeansOfNormalized(normalized.data(), rows);
  const double sigma = std::exp(actor_->log_std());
  for (int k = 0; k < rows; ++k) {
    auto [e, i] = (*who)[k];
    LowEnv& s = envs_[e];
    transitions().Open(e * config_.uav.count + i);
    const double u = means[k] + sigma * rng().Normal();
    double fraction = LowActionToFraction(u, config_.low.min_speed_fraction);
    if (config_.low.safety_cap)
      fraction = CapFraction(fraction, raw[size_t(k) * kF + SpeedObservation::kMarginAtMax],
                             plan_fraction_);
    s.airspeed[i] = fraction * s.env->max_airspeed_mpm();
    obs_.insert(obs_.end(), normalized.begin() + size_t(k) * kF,
                normalized.begin() + size_t(k + 1) * kF);
    act_.push_back(static_cast<float>(u));
    const int o = s.env->uav_carried_order(i);
    s.before[i] = {o >= 0 ? s.day->orders[o].deadline_min : -1.0, s.env->uav_stranded(i),
                   double(s.env->pending_orders()) / s.env->num_uavs()};
  }
}

void LowTrainer::StepAndScore(const std::vector<std::pair<int, int>>& who) {
  for (auto& s : envs_) {
    s.events.Clear();
    s.env->MicroStep(s.airspeed);
    std::fill(s.airspeed.begin(), s.airspeed.end(), 0.0);
  }
  for (const auto& [e, i] : who) {
    LowEnv& s = envs_[e];
    const SensingEnv& env = *s.env;
    const int agent = e * config_.uav.count + i;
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
    transitions().AddReward(agent, ScaleReward(agent, reward, terminal));
    if (terminal) {
      transitions().Terminate(agent);
      returns_sum_ += flight_return_[agent];
      ++returns_n_;
      flight_return_[agent] = 0;
    }
  }
}

int LowTrainer::Collect() {
  TransitionStore& store = transitions();
  store.Clear();
  obs_.clear();
  act_.clear();
  boot_obs_.clear();
  std::vector<std::pair<int, int>> who;  // (env, uav) per new row
  while (store.rows() < spec_.ppo.rollout) {
    CheckInterrupt();
    Act(&who);
    clock().Mark("collect: speed policy");  // observations and the actor's airspeeds
    StepAndScore(who);
    clock().Mark("collect: flight");
    // Days that ended: bootstrap the flights still in the air, start a new day.
    for (size_t e = 0; e < envs_.size(); ++e) {
      if (!envs_[e].env->done()) continue;
      BootstrapOpenFlights(static_cast<int>(e));
      for (int i = 0; i < config_.uav.count; ++i) {
        store.Drop(e * config_.uav.count + i);
        flight_return_[e * config_.uav.count + i] = 0;
      }
      ResetEnv(static_cast<int>(e));
    }
  }
  // Rollout boundary: flights still open bootstrap from their next observation.
  for (size_t e = 0; e < envs_.size(); ++e) BootstrapOpenFlights(static_cast<int>(e));
  norm_.Normalize(boot_obs_.data(), static_cast<int>(store.bootstraps()));
  return store.rows();
}

EvaluateFn LowTrainer::Evaluator(int rows) {
  auto obs = torch::from_blob(obs_.data(), {rows, kF}, torch::kFloat32);
  auto act = torch::from_blob(act_.data(), {rows, 1}, torch::kFloat32);
  return [this, obs, act](const torch::Tensor& index) {
    return policy_->Evaluate(obs.index_select(0, index), act.index_select(0, index));
  };
}

std::vector<float> LowTrainer::BootstrapValues() {
  torch::NoGradGuard no_grad;
  const int64_t n = static_cast<int64_t>(transitions().bootstraps());
  auto v =
      policy_->Value(torch::from_blob(boot_obs_.data(), {n, kF}, torch::kFloat32)).contiguous();
  return std::vector<float>(v.data_ptr<float>(), v.data_ptr<float>() + n);
}

void LowTrainer::ExportPolicy(const std::string& path) {
  WeightFile w;
  ExportLowPolicy(policy_, norm_, &w);
  w.Save(path);
}

void LowTrainer::Sync() {
  WeightFile w;
  ExportLowPolicy(policy_, norm_, &w);
  actor_ = std::make_unique<LowModel>(LowModel::FromWeights(w, Info()));
}

void LowTrainer::StartAtBestConstant() {
  SpeedComparison cmp =
      CompareConstantSpeeds(source_, config_, config_.low.train.dispatcher,
                            config_.low.train.init_fractions, val_episodes(), threads());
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
  WriteFileAtomically(JoinPath(out_dir(), "init_speed.csv"), csv);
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

void LowTrainer::KeepPolicy(const Validation& v) {
  ExportPolicy(JoinPath(out_dir(), "policy.bin"));
  LowModelCard card;
  card.info = Info();
  card.city = config_.city.name;
  card.selected_update = progress().updates;
  card.selected_step = progress().steps;
  card.val_profit = v.profit;
  card.minute_value = prices_.minute_value;
  card.init_fraction = init_fraction_;
  WriteLowModelCard(out_dir(), card);
}

CurveWindow LowTrainer::TakeCurveWindow() {
  CurveWindow w;
  w.episode_return = returns_n_ ? returns_sum_ / returns_n_ : 0;
  w.energy_per_km = sum_km_ > 0 ? sum_energy_j_ / sum_km_ : 0;
  w.late_rate = deliveries_ ? double(late_deliveries_) / deliveries_ : 0;
  w.note =
      fmt::format("flight return {:.2f}  J/m {:.1f}", w.episode_return, w.energy_per_km / 1000);
  returns_sum_ = 0;
  returns_n_ = 0;
  sum_energy_j_ = sum_km_ = 0;
  deliveries_ = late_deliveries_ = 0;
  return w;
}

// The kept policy against v_max on the validation episodes, for stdout.
std::string LowTrainer::Summary(const TrainingResult& result, bool resumed) {
  const LowModel best = LowModel::Load(out_dir());
  auto score = [&](const LowModel* model) {
    return Summarise(PlayWithController(source_, config_, val_episodes(), model, threads()));
  };
  const Validation reference = score(nullptr), learned = score(&best);
  const PairedDelta vs_max = ComparePaired(reference.profits, learned.profits);
  auto change = [](double after, double before) {
    return 100 * (after / std::max(1e-9, before) - 1);
  };
  const auto& r = reference.columns;
  const auto& l = learned.columns;
  std::string s = fmt::format(
      "train-low: {} UAV transitions, {} updates in {:.0f} s ({:.0f} transitions/s){}; best on "
      "val at update {}\n",
      result.steps, result.updates, result.seconds, result.samples_per_s,
      resumed ? " (resumed)" : "", result.best_update);
  s += fmt::format("validation ({} episodes, dispatcher {})   max speed    learned\n",
                   val_episodes().size(), config_.low.train.dispatcher);
  s += fmt::format("  energy (kWh/day)                        {:10.1f} {:10.1f}  ({:+.1f}%)\n",
                   r[kEnergyKwh], l[kEnergyKwh], change(l[kEnergyKwh], r[kEnergyKwh]));
  s += fmt::format("  orders delivered on time / day          {:10.1f} {:10.1f}  ({:+.1f}%)\n",
                   r[kOrdersOnTime], l[kOrdersOnTime], change(l[kOrdersOnTime], r[kOrdersOnTime]));
  s += fmt::format("  orders delivered / day                  {:10.1f} {:10.1f}\n", r[kOrdersDone],
                   l[kOrdersDone]);
  s += fmt::format("  forced returns / day                    {:10.1f} {:10.1f}\n",
                   r[kForcedReturns], l[kForcedReturns]);
  s += fmt::format("  profit J (cents/day)                    {:10.0f} {:10.0f}  ({}, paired)\n",
                   reference.profit, learned.profit, FormatRelative(vs_max));
  return s;
}

}  // namespace

TrainingResult RunTrainLow(const TrainLowOptions& options) {
  if (options.data_dir.empty()) throw UsageError("train-low needs --data DIR (a city folder)");
  if (options.out_dir.empty()) throw UsageError("train-low needs --out DIR");
  LowTrainer trainer(options);
  return trainer.Run();
}

}  // namespace tsrl
