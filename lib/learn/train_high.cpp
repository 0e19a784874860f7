#include "learn/train_high.h"

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>

#include "core/eval/episode.h"
#include "core/eval/paired.h"
#include "core/infer/dispatch_model.h"
#include "core/infer/low_model.h"
#include "core/infer/weights.h"
#include "core/policy/dispatch_step.h"
#include "core/policy/heuristics.h"
#include "core/policy/learned_dispatch.h"
#include "core/policy/learned_methods.h"
#include "core/policy/learned_speed.h"
#include "core/policy/model_card.h"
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
#include "learn/dispatch_learner.h"
#include "learn/gae.h"
#include "learn/ppo.h"
#include "learn/training_log.h"

namespace tsrl {

namespace {

constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;

int64_t KeyOf(MacroAction a) { return a.task == MacroAction::kNoTask ? 0 : a.task + 1; }

// What the learner needs beside the observation to score decision `a` (most methods: nothing).
std::vector<float> ContextOf(const DispatchPolicy& policy, MacroAction a) {
  std::vector<float> context(policy.ContextWidth());
  if (!context.empty()) policy.RowContext(a, context.data());
  return context;
}

// A decision to store: the observation it was made on, its (UAV, key) and row context.
using Record = std::function<void(const DispatchObservation&, int uav, int64_t key,
                                  const std::vector<float>& context)>;

// The rollout policy as a Dispatcher for PlayDispatchStep, handing every decision it makes to
// `record` (before it is applied, with the observation it was made on), its inner decisions
// (DyPS's roles) first.
class RecordingDispatcher : public Dispatcher {
 public:
  RecordingDispatcher(DispatchPolicy* policy, Rng* rng, Record record)
      : policy_(policy), rng_(rng), record_(std::move(record)) {}
  MacroAction Decide(const DispatchObservation& obs) override {
    MacroAction a = policy_->Decide(obs, /*greedy=*/false, rng_);
    for (const InnerDecision& d : policy_->TakeInnerDecisions())
      record_(obs, d.uav, d.key, d.context);
    if (!a.is_stop()) record_(obs, a.uav, KeyOf(a), ContextOf(*policy_, a));
    return a;
  }
  bool WantsAnother() const override { return policy_->WantsAnother(); }

 private:
  DispatchPolicy* policy_;
  Rng* rng_;
  Record record_;
};

// Behaviour cloning's dispatcher: SFG decides on each observation, the policy says which
// decision of its own that demonstrates (DispatchPolicy::Imitate), and that is recorded. SFG
// has no inner decisions to demonstrate.
class ImitatingDispatcher : public Dispatcher {
 public:
  ImitatingDispatcher(DispatchPolicy* policy, Record record)
      : policy_(policy), record_(std::move(record)) {}
  MacroAction Decide(const DispatchObservation& obs) override {
    MacroAction a = policy_->Imitate(obs, sfg_.Decide(obs));
    policy_->TakeInnerDecisions();
    if (!a.is_stop()) record_(obs, a.uav, KeyOf(a), ContextOf(*policy_, a));
    return a;
  }
  bool WantsAnother() const override { return policy_->WantsAnother(); }

 private:
  DispatchPolicy* policy_;
  SensingFirstGreedy sfg_;
  Record record_;
};

// An environment's rollout policy as the Dispatcher a checkpoint saves and restores the
// episode state of (DyPS's roles and trajectories; nothing for the stateless methods).
class PolicyEpisodeState : public Dispatcher {
 public:
  explicit PolicyEpisodeState(DispatchPolicy* policy) : policy_(policy) {}
  void Reset(uint64_t episode_seed) override { policy_->Reset(episode_seed); }
  MacroAction Decide(const DispatchObservation&) override {
    throw std::logic_error("PolicyEpisodeState only carries a policy's state");
  }
  void SaveState(ByteWriter* out) const override { policy_->SaveState(out); }
  void LoadState(ByteReader* in) override { policy_->LoadState(in); }

 private:
  DispatchPolicy* policy_;
};

// One environment with its frozen velocity controller.
struct HighEnv {
  std::unique_ptr<SensingEnv> env;
  std::unique_ptr<DispatchPolicy> policy;  // the rollout policy, with this episode's state
  std::unique_ptr<LearnedSpeedController> low;
  std::unique_ptr<DayScenario> day;
  DispatchObservation obs;
  SpeedObservation speed_obs;
  std::vector<double> fractions, airspeed;
  int open_row = -1;
  double discount = 1;  // gamma^(macro steps since open_row's decision)
  double episode_return = 0;
  double km = 0;  // ground distance flown, for the curve's energy per km
};

// Plays K micro steps (fewer at the day's end) with the velocity controller.
void RunMacroStep(HighEnv& h, int k) {
  SensingEnv& env = *h.env;
  const double vmax = env.max_airspeed_mpm();
  for (int s = 0; s < k && !env.done(); ++s) {
    env.BuildSpeedObservation(&h.speed_obs);
    h.low->Act(h.speed_obs, std::span<double>(h.fractions.data(), h.speed_obs.rows));
    std::fill(h.airspeed.begin(), h.airspeed.end(), 0.0);
    for (int r = 0; r < h.speed_obs.rows; ++r)
      h.airspeed[h.speed_obs.uav[r]] = h.fractions[r] * vmax;
    env.MicroStep(h.airspeed);
    for (int i = 0; i < env.num_uavs(); ++i) h.km += env.uav_step(i).distance_m / 1000;
  }
}

// What a validation measures, means per episode, and the per-episode profits for pairing.
struct ValScore {
  std::vector<double> profits;
  double profit = 0, orders_done = 0, sensing_done = 0, energy_kwh = 0;
};

// Plays the validation episodes with the greedy dispatcher over the frozen velocity controller.
ValScore Validate(const ScenarioSource& source, const Config& config,
                  const std::vector<EpisodeKey>& episodes, const LowModel& low,
                  const DispatchPolicy& model, int threads) {
  auto metrics = PlayEpisodes(
      source, config, episodes,
      [&] {
        return Components{std::make_unique<LearnedDispatcher>(model.Clone(), /*sample=*/false),
                          std::make_unique<LearnedSpeedController>(low)};
      },
      threads);
  ValScore v;
  v.profits = Profits(metrics);
  for (const auto& m : metrics) {
    v.profit += m.profit;
    v.orders_done += m.orders_done;
    v.sensing_done += m.sensing_done;
    v.energy_kwh += m.energy_j / 3.6e6;
  }
  const double n = std::max<size_t>(1, metrics.size());
  v.profit /= n;
  v.orders_done /= n;
  v.sensing_done /= n;
  v.energy_kwh /= n;
  return v;
}

// The method's network, initialised from the training seed.
std::unique_ptr<DispatchLearner> MakeSeededLearner(const Config& c, const std::string& name) {
  torch::manual_seed(DeriveSeed(c.high.train.seed, {HashString("high-init")}) & 0x7fffffffffffull);
  return MakeLearner(name, c);
}

class HighTrainer {
 public:
  explicit HighTrainer(const TrainHighOptions& opt)
      : opt_(opt),
        config_(opt.config),
        method_(TrainingMethod(opt.method, &label_)),
        lambda_shape_(opt.method == "wo-sr" ? 0.0 : opt.config.reward.lambda_shape),
        source_(ScenarioSource::FromCityFolder(opt.config, opt.data_dir)),
        low_(LowModel::Load(opt.low_dir)),
        learner_(MakeSeededLearner(opt.config, method_.name)),
        ppo_(opt.config.high.ppo, learner_->module().parameters(), opt.config.high.train.seed),
        norm_uav_(kFu),
        norm_task_(kFz),
        norm_global_(kFg),
        scaler_(opt.config.high.train.num_envs, opt.config.high.ppo.gamma),
        rng_(DeriveSeed(opt.config.high.train.seed, {HashString("train-high")})),
        curve_(JoinPath(opt.out_dir, "curve.csv"), CurveColumns({"macro_reward", "profit"})),
        val_(JoinPath(opt.out_dir, "val.csv"),
             ValColumns({"orders_done", "sensing_done", "energy_kwh"})) {
    train_days_ = source_.Days(DaySplit::kTrain);
    std::vector<Date> val_days = source_.Days(DaySplit::kVal, config_.high.train.val_days);
    if (train_days_.empty()) throw UsageError(opt.data_dir + " has no train days");
    if (val_days.empty()) val_days = {train_days_.back()};
    val_episodes_ = EpisodeGrid(val_days, config_.high.train.val_seeds);
    card_.method = label_;
    card_.dispatcher = method_.name;
    card_.speed = method_.speed;
    card_.low_dir = std::filesystem::absolute(opt.low_dir).string();
    card_.baseline = method_.baseline;
    card_.variant = opt.method;
    card_.architecture = learner_->Architecture();
    card_.trained_uavs = config_.uav.count;
    card_.city = config_.city.name;
  }

  TrainingResult Run();

 private:
  void ResetEnv(int e);
  int CollectRollout();
  PpoStats Update(int rows);
  void Sync();
  void Export(const std::string& path);
  void SaveCheckpoint();
  void LoadCheckpoint(CheckpointReader* ck);
  // Builds the environments; fresh on random train days, or restored from the checkpoint.
  void SetUpEnvs(CheckpointReader* restore_from);
  void WriteCurves();
  void Bootstrap(int e);
  // A simulator flown by the frozen velocity controller, before its first day.
  void InitEnv(HighEnv* h) const;
  // The day of environment e ended: its open transition is terminal or bootstraps
  // (high.train.day_end).
  void EndDay(int e);
  // Behaviour cloning of the sensing-first greedy dispatcher (high.train.init = sfg): the
  // network learns SFG's decisions before PPO starts from it.
  void CloneSfg();
  // Validates the current policy, keeps it when it beats the best so far (paired), and
  // records the comparison in val.csv.
  void ValidateAndSelect();
  // Stores a decision of environment e (its observation before the decision is applied).
  void RecordDecision(int e, const DispatchObservation& obs, int uav, int64_t key,
                      const std::vector<float>& context);

  const TrainHighOptions& opt_;
  Config config_;
  std::string label_;  // the method as tables print it
  const LearnedMethod& method_;
  double lambda_shape_;
  ScenarioSource source_;
  LowModel low_;
  std::vector<Date> train_days_;
  std::vector<EpisodeKey> val_episodes_;
  std::unique_ptr<DispatchLearner> learner_;
  Ppo ppo_;
  RunningMeanStd norm_uav_, norm_task_, norm_global_;  // live statistics
  RunningMeanStd snap_uav_, snap_task_, snap_global_;  // what the rollout policy uses
  RewardScaler scaler_;
  Rng rng_;
  std::unique_ptr<DispatchPolicy> model_;  // the rollout policy (snapshot of the learner)
  ModelCard card_;                         // model.yaml, completed by model selection
  std::vector<HighEnv> envs_;

  ObservationStore obs_, boot_;
  std::vector<int64_t> act_uav_, act_key_;
  std::vector<float> rew_, discounts_;
  std::vector<int> next_, boot_row_;
  std::vector<uint8_t> term_;
  std::vector<float> raw_uav_, raw_task_,
      raw_global_;  // this rollout's raw rows, for the statistics

  TrainingProgress progress_;
  std::vector<double> best_profits_;  // the selected policy's validation profits, per episode
  double reward_sum_ = 0;
  int reward_n_ = 0;
  double day_return_sum_ = 0, day_profit_sum_ = 0, day_energy_ = 0, day_km_ = 0;
  int days_done_ = 0, day_orders_ = 0, day_late_ = 0;
  TrainingTable curve_, val_;
};

void HighTrainer::ResetEnv(int e) {
  HighEnv& h = envs_[e];
  Date date = train_days_[rng_.UniformInt(train_days_.size())];
  uint64_t seed = rng_.UniformInt(1u << 30);
  h.day = std::make_unique<DayScenario>(source_.Make(date, seed));
  h.env->Reset(*h.day);
  if (h.policy) h.policy->Reset(seed);
  h.open_row = -1;
  h.discount = 1;
  h.episode_return = 0;
}

void HighTrainer::Sync() {
  snap_uav_ = norm_uav_;
  snap_task_ = norm_task_;
  snap_global_ = norm_global_;
  WeightFile w;
  learner_->ExportWeights(&w);
  ExportNormalizers(snap_uav_, snap_task_, snap_global_, &w);
  model_ = method_.load(w, card_);
  for (HighEnv& h : envs_) {
    std::unique_ptr<DispatchPolicy> next = model_->Clone();
    if (h.policy) next->TakeEpisodeStateFrom(*h.policy);
    h.policy = std::move(next);
  }
}

void HighTrainer::Export(const std::string& path) {
  WeightFile w;
  learner_->ExportWeights(&w);
  ExportNormalizers(snap_uav_, snap_task_, snap_global_, &w);
  w.Save(path);
}

void HighTrainer::RecordDecision(int e, const DispatchObservation& obs, int uav, int64_t key,
                                 const std::vector<float>& context) {
  HighEnv& h = envs_[e];
  const int row = obs_.size();
  obs_.Add(obs, snap_uav_, snap_task_, snap_global_, context);
  raw_uav_.insert(raw_uav_.end(), obs.uav.begin(), obs.uav.end());
  raw_task_.insert(raw_task_.end(), obs.task.begin(), obs.task.end());
  raw_global_.insert(raw_global_.end(), obs.global.begin(), obs.global.end());
  act_uav_.push_back(uav);
  act_key_.push_back(key);
  rew_.push_back(0.f);
  discounts_.push_back(static_cast<float>(config_.high.ppo.gamma));
  next_.push_back(-1);
  term_.push_back(0);
  // The previous decision's transition ends here: after the macro steps since it, or, for a
  // second decision in the same macro step, at once (discount 1, no reward in between).
  if (h.open_row >= 0) {
    next_[h.open_row] = row;
    discounts_[h.open_row] = static_cast<float>(h.discount);
  }
  h.open_row = row;
  h.discount = 1;
  ++progress_.steps;
}

void HighTrainer::EndDay(int e) {
  HighEnv& h = envs_[e];
  if (config_.high.train.day_end == DayEnd::kBootstrap || h.open_row < 0) return Bootstrap(e);
  term_[h.open_row] = 1;  // nothing after the day counts in J
  discounts_[h.open_row] = static_cast<float>(h.discount);
  h.open_row = -1;
}

void HighTrainer::Bootstrap(int e) {
  HighEnv& h = envs_[e];
  if (h.open_row < 0) return;
  h.env->BuildDispatchObservation(&h.obs);
  boot_.Add(h.obs, snap_uav_, snap_task_, snap_global_);
  boot_row_.push_back(h.open_row);
  discounts_[h.open_row] = static_cast<float>(h.discount);
  h.open_row = -1;
}

int HighTrainer::CollectRollout() {
  obs_.Clear();
  boot_.Clear();
  act_uav_.clear();
  act_key_.clear();
  rew_.clear();
  discounts_.clear();
  next_.clear();
  term_.clear();
  boot_row_.clear();
  raw_uav_.clear();
  raw_task_.clear();
  raw_global_.clear();
  const double gamma = config_.high.ppo.gamma;
  while (obs_.size() < config_.high.ppo.rollout) {
    CheckInterrupt();
    for (size_t e = 0; e < envs_.size(); ++e) {
      HighEnv& h = envs_[e];
      SensingEnv& env = *h.env;
      RecordingDispatcher rollout(h.policy.get(), &rng_,
                                  [&](const DispatchObservation& obs, int uav, int64_t key,
                                      const std::vector<float>& context) {
                                    RecordDecision(static_cast<int>(e), obs, uav, key, context);
                                  });
      PlayDispatchStep(env, rollout, &h.obs);
      MacroRewardMeter meter(config_, lambda_shape_);
      meter.Begin(env);
      double energy_before = env.metrics().energy_j;
      const double km_before = h.km;
      RunMacroStep(h, config_.sim.K);
      day_km_ += h.km - km_before;
      double r = meter.End(env).total();
      h.episode_return += r;
      day_energy_ += env.metrics().energy_j - energy_before;
      if (h.open_row >= 0) {
        float scaled = config_.high.ppo.normalize_rewards
                           ? scaler_.Scale(static_cast<int>(e), r, env.done())
                           : static_cast<float>(r);
        rew_[h.open_row] += static_cast<float>(h.discount) * scaled;
        h.discount *= gamma;
        reward_sum_ += r;
        ++reward_n_;
      }
      if (env.done()) {
        EndDay(static_cast<int>(e));
        const EpisodeMetrics& m = env.metrics();
        day_return_sum_ += h.episode_return;
        day_profit_sum_ += m.profit;
        day_orders_ += m.orders_done;
        day_late_ += m.orders_late;
        ++days_done_;
        ResetEnv(static_cast<int>(e));
      }
    }
  }
  for (size_t e = 0; e < envs_.size(); ++e) Bootstrap(static_cast<int>(e));
  // The statistics take this rollout's observations for the next one.
  norm_uav_.Update(raw_uav_.data(), static_cast<int>(raw_uav_.size() / kFu));
  norm_task_.Update(raw_task_.data(), static_cast<int>(raw_task_.size() / kFz));
  norm_global_.Update(raw_global_.data(), static_cast<int>(raw_global_.size() / kFg));
  return obs_.size();
}

PpoStats HighTrainer::Update(int rows) {
  DispatchBatch all = obs_.Tensors();
  auto uav = torch::from_blob(act_uav_.data(), {rows}, torch::kInt64);
  auto key = torch::from_blob(act_key_.data(), {rows}, torch::kInt64);
  EvaluateFn evaluate = [&](const torch::Tensor& index) {
    return learner_->Evaluate(SelectRows(all, index), uav.index_select(0, index),
                              key.index_select(0, index));
  };
  AdvantageFn advantages = [&](const std::vector<float>& values, std::vector<float>* adv,
                               std::vector<float>* ret) {
    GaeInput in;
    in.rewards = rew_;
    in.values = values;
    in.terminal = term_;
    in.next_index = next_;
    in.discounts = discounts_;
    in.next_values.assign(rows, 0.f);
    if (!boot_row_.empty()) {
      torch::NoGradGuard no_grad;
      auto v = learner_->Values(boot_.Tensors()).contiguous();
      for (size_t k = 0; k < boot_row_.size(); ++k)
        in.next_values[boot_row_[k]] = v.data_ptr<float>()[k];
    }
    ComputeGae(in, config_.high.ppo.gamma, config_.high.ppo.gae_lambda, adv, ret);
  };
  return ppo_.Update(rows, evaluate, advantages,
                     double(progress_.steps) / double(config_.high.train.total_steps));
}

void HighTrainer::SaveCheckpoint() {
  CheckpointWriter ck;
  ck.Module("net", learner_->module());
  ck.Normalizer("norm_uav", norm_uav_);
  ck.Normalizer("norm_task", norm_task_);
  ck.Normalizer("norm_global", norm_global_);
  ck.Normalizer("reward_norm", scaler_.stats());
  SaveTrainingState(&ck, ppo_, rng_, progress_);
  std::vector<double> returns, km;
  for (size_t e = 0; e < envs_.size(); ++e) {
    PolicyEpisodeState policy(envs_[e].policy.get());
    SaveEpisode(&ck, "env" + std::to_string(e), *envs_[e].env, &policy);
    returns.push_back(envs_[e].episode_return);
    km.push_back(envs_[e].km);
  }
  SaveDoubles(&ck, "episode_returns", returns);
  SaveDoubles(&ck, "episode_km", km);
  SaveDoubles(&ck, "reward_returns", scaler_.returns());
  SaveDoubles(&ck, "day_sums",
              {day_return_sum_, day_profit_sum_, double(days_done_), double(day_orders_),
               double(day_late_)});
  SaveDoubles(&ck, "best_val_profits", best_profits_);
  ck.Save(CheckpointPath(opt_.out_dir));
}

void HighTrainer::LoadCheckpoint(CheckpointReader* ck) {
  ck->Module("net", learner_->module());
  ck->Normalizer("norm_uav", &norm_uav_);
  ck->Normalizer("norm_task", &norm_task_);
  ck->Normalizer("norm_global", &norm_global_);
  ck->Normalizer("reward_norm", &scaler_.stats());
  LoadTrainingState(ck, &ppo_, &rng_, &progress_);
  std::vector<double> sums = RestoreDoubles(ck, "day_sums", 5);
  day_return_sum_ = sums[0];
  day_profit_sum_ = sums[1];
  days_done_ = static_cast<int>(sums[2]);
  day_orders_ = static_cast<int>(sums[3]);
  day_late_ = static_cast<int>(sums[4]);
  best_profits_ = RestoreDoubles(ck, "best_val_profits", val_episodes_.size());
  curve_.Reload();
  val_.Reload();
}

void HighTrainer::InitEnv(HighEnv* h) const {
  h->env = std::make_unique<SensingEnv>(config_);
  h->low = std::make_unique<LearnedSpeedController>(low_);
  h->fractions.assign(config_.uav.count, 0);
  h->airspeed.assign(config_.uav.count, 0);
  h->speed_obs.Reserve(config_.uav.count);
  h->env->set_planning_airspeed(h->low->planning_fraction() * h->env->max_airspeed_mpm());
}

void HighTrainer::SetUpEnvs(CheckpointReader* restore_from) {
  envs_.resize(config_.high.train.num_envs);
  for (size_t e = 0; e < envs_.size(); ++e) {
    HighEnv& h = envs_[e];
    InitEnv(&h);
    h.policy = model_->Clone();
    PolicyEpisodeState policy(h.policy.get());
    if (restore_from)
      RestoreEpisode(restore_from, "env" + std::to_string(e), source_, h.env.get(), &policy,
                     &h.day);
    else
      ResetEnv(static_cast<int>(e));
  }
  if (!restore_from) return;
  std::vector<double> returns = RestoreDoubles(restore_from, "episode_returns", envs_.size());
  std::vector<double> km = RestoreDoubles(restore_from, "episode_km", envs_.size());
  for (size_t e = 0; e < envs_.size(); ++e) {
    envs_[e].episode_return = returns[e];
    envs_[e].km = km[e];
  }
  scaler_.set_returns(RestoreDoubles(restore_from, "reward_returns", scaler_.returns().size()));
}

void HighTrainer::WriteCurves() {
  curve_.Write();
  val_.Write();
}

void HighTrainer::CloneSfg() {
  const auto t0 = std::chrono::steady_clock::now();
  const int64_t wanted = config_.high.train.bc_decisions;
  Rng rng(DeriveSeed(config_.high.train.seed, {HashString("clone-sfg")}));
  std::vector<DispatchObservation> seen;
  std::vector<MacroAction> taken;
  std::vector<std::vector<float>> contexts;
  Sync();  // the policy that says how this method would make each demonstrated decision
  // The demonstrations come from SFG's episodes, each decision as this method would make it.
  ImitatingDispatcher demo(model_.get(), [&](const DispatchObservation& obs, int uav, int64_t key,
                                             const std::vector<float>& context) {
    seen.push_back(obs);
    taken.push_back({uav, static_cast<int>(key) - 1});
    contexts.push_back(context);
  });
  HighEnv h;
  InitEnv(&h);
  while (static_cast<int64_t>(seen.size()) < wanted) {
    const Date date = train_days_[rng.UniformInt(train_days_.size())];
    h.day = std::make_unique<DayScenario>(source_.Make(date, rng.UniformInt(1u << 30)));
    h.env->Reset(*h.day);
    model_->Reset(h.day->seed);
    while (!h.env->done() && static_cast<int64_t>(seen.size()) < wanted) {
      CheckInterrupt();
      PlayDispatchStep(*h.env, demo, &h.obs);
      RunMacroStep(h, config_.sim.K);
    }
  }
  // The observation statistics start from SFG's states, as PPO's rollouts would have them.
  for (const auto& o : seen) {
    norm_uav_.Update(o.uav.data(), o.num_uavs);
    norm_task_.Update(o.task.data(), o.num_tasks);
    norm_global_.Update(o.global.data(), 1);
  }
  Sync();
  ObservationStore store;
  std::vector<int64_t> uav, key;
  for (size_t k = 0; k < seen.size(); ++k) {
    store.Add(seen[k], snap_uav_, snap_task_, snap_global_, contexts[k]);
    uav.push_back(taken[k].uav);
    key.push_back(KeyOf(taken[k]));
  }
  DispatchBatch all = store.Tensors();
  auto uav_t = torch::from_blob(uav.data(), {int64_t(uav.size())}, torch::kInt64);
  auto key_t = torch::from_blob(key.data(), {int64_t(key.size())}, torch::kInt64);
  const int64_t n = static_cast<int64_t>(seen.size());
  const int64_t batch = std::max(1, config_.high.ppo.rollout / config_.high.ppo.minibatches);
  FlatAdam& adam = ppo_.optimizer();
  adam.set_lr(config_.high.ppo.lr);
  double last_loss = 0;
  for (int epoch = 0; epoch < config_.high.train.bc_epochs; ++epoch) {
    std::vector<int64_t> order(n);
    for (int64_t k = 0; k < n; ++k) order[k] = k;
    for (int64_t k = n - 1; k > 0; --k) std::swap(order[k], order[rng.UniformInt(k + 1)]);
    double loss_sum = 0;
    int batches = 0;
    for (int64_t start = 0; start < n; start += batch) {
      CheckInterrupt();
      const int64_t len = std::min(batch, n - start);
      auto index = torch::from_blob(order.data() + start, {len}, torch::kInt64).clone();
      PolicyEval e = learner_->Evaluate(SelectRows(all, index), uav_t.index_select(0, index),
                                        key_t.index_select(0, index));
      torch::Tensor loss = -e.logp.mean();
      adam.ZeroGrad();
      loss.backward();
      adam.Step(config_.high.ppo.max_grad_norm);
      loss_sum += loss.item<double>();
      ++batches;
    }
    last_loss = loss_sum / std::max(1, batches);
    log::Debug("cloning SFG: epoch {} of {}, cross-entropy {:.4f}", epoch + 1,
               config_.high.train.bc_epochs, last_loss);
  }
  // PPO starts with fresh optimiser moments: the cloning's are not its gradients.
  adam.first_moment().zero_();
  adam.second_moment().zero_();
  adam.set_steps(0);
  Sync();
  // Replayed in order, so a method's state within a macro step evolves as it did.
  int agree = 0;
  model_->Reset(0);
  for (size_t k = 0; k < seen.size(); ++k) {
    MacroAction a = model_->Decide(seen[k], /*greedy=*/true, nullptr);
    model_->TakeInnerDecisions();
    agree += a.uav == taken[k].uav && a.task == taken[k].task;
  }
  log::Info(
      "cloned SFG from {} decisions in {:.0f} s: cross-entropy {:.3f}, the greedy policy "
      "takes the demonstrated decision {:.1f} % of the time",
      n, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), last_loss,
      100.0 * agree / std::max<size_t>(1, seen.size()));
}

void HighTrainer::ValidateAndSelect() {
  ValScore v = Validate(source_, config_, val_episodes_, low_, *model_, opt_.run.threads);
  const SelectionStep selection =
      SelectCandidate(v.profits, v.profit, config_.high.train.select, &best_profits_, &progress_);
  const PairedDelta& d = selection.vs_kept;
  const bool best = selection.keep;
  log::Debug(
      "validation at update {}: profit {:.0f}, {} vs the best so far, orders {:.1f}, "
      "sensing {:.1f}{}",
      progress_.updates, v.profit, FormatRelative(d), v.orders_done, v.sensing_done,
      best ? " (best)" : "");
  CsvLine row = ValRow(progress_.updates, progress_.steps, v.profit, d, selection.had_kept);
  if (best) {
    Export(JoinPath(opt_.out_dir, "policy.bin"));
    card_.selected_update = progress_.updates;
    card_.selected_step = progress_.steps;
    card_.val_profit = v.profit;
    WriteModelCard(opt_.out_dir, card_);
  }
  val_.Append(row.AddFixed(v.orders_done, 2)
                  .AddFixed(v.sensing_done, 2)
                  .AddFixed(v.energy_kwh, 3)
                  .Add(best ? 1 : 0)
                  .Finish());
}

TrainingResult HighTrainer::Run() {
  auto t_start = std::chrono::steady_clock::now();
  RunInfo run = opt_.run;
  run.seeds["high.train.seed"] = std::to_string(config_.high.train.seed);
  TrainingRun training = OpenTrainingRun(opt_.out_dir, config_, run, opt_.resume);
  RunFolder& folder = *training.folder;
  const bool resumed = training.resumed;
  std::unique_ptr<CheckpointReader> checkpoint;
  if (resumed) {
    checkpoint = std::make_unique<CheckpointReader>(CheckpointPath(opt_.out_dir));
    LoadCheckpoint(checkpoint.get());
    log::Info("resuming at step {} (update {})", progress_.steps, progress_.updates);
  } else if (config_.high.train.init == HighInit::kSfg) {
    CloneSfg();
  }
  Sync();
  SetUpEnvs(checkpoint.get());
  checkpoint.reset();
  // The starting policy is the first candidate of model selection: training must beat it.
  if (!resumed) ValidateAndSelect();
  Progress progress("train-high", config_.high.train.total_steps, "decisions");
  progress.Set(progress_.steps);
  const int64_t first_step = progress_.steps;
  const int interrupt_after = InjectedUpdateInterrupt();
  while (progress_.steps < config_.high.train.total_steps) {
    auto t0 = std::chrono::steady_clock::now();
    const int64_t steps_before = progress_.steps;
    int rows = CollectRollout();
    PpoStats st = Update(rows);
    ++progress_.updates;
    Sync();
    if (progress_.updates == interrupt_after) SetInterruptForTesting(SIGINT);
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double sps = secs > 0 ? double(progress_.steps - steps_before) / secs : 0;
    double day_return = days_done_ ? day_return_sum_ / days_done_ : 0;
    double day_profit = days_done_ ? day_profit_sum_ / days_done_ : 0;
    curve_.Append(CurveRow(progress_.steps, day_return, st, day_km_ > 0 ? day_energy_ / day_km_ : 0,
                           day_orders_ ? double(day_late_) / day_orders_ : 0, sps)
                      .AddFixed(reward_n_ ? reward_sum_ / reward_n_ : 0, 3)
                      .AddFixed(day_profit, 2)
                      .Finish());
    if (days_done_) {
      day_return_sum_ = day_profit_sum_ = 0;
      days_done_ = day_orders_ = day_late_ = 0;
    }
    reward_sum_ = 0;
    reward_n_ = 0;
    day_energy_ = day_km_ = 0;
    progress.Set(progress_.steps);
    char note[160];
    std::snprintf(note, sizeof note, "day profit %.0f  %.0f decisions/s", day_profit, sps);
    if (day_profit != 0) progress.SetNote(note);

    const bool last = progress_.steps >= config_.high.train.total_steps;
    if (progress_.updates % config_.high.train.eval_every == 0 || last) ValidateAndSelect();
    if (progress_.updates % config_.high.train.checkpoint_every == 0 || last) {
      WriteCurves();
      SaveCheckpoint();
      log::Debug("checkpoint at update {} (step {})", progress_.updates, progress_.steps);
    }
  }
  progress.Finish();
  WriteCurves();
  Export(JoinPath(opt_.out_dir, "last_policy.bin"));

  TrainingResult result = FinishedRun(progress_, first_step, t_start);
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "train-high (%s): %lld decisions, %d updates in %.0f s (%.0f decisions/s)%s\n"
                "  best on %zu val episodes at update %d: profit %.0f cents/day -> %s/policy.bin, "
                "model.yaml\n",
                label_.c_str(), static_cast<long long>(progress_.steps), progress_.updates,
                result.seconds, result.samples_per_s, resumed ? " (resumed)" : "",
                val_episodes_.size(), progress_.best_update, progress_.best_score,
                opt_.out_dir.c_str());
  result.summary = buf;
  folder.Complete({{"steps", std::to_string(progress_.steps)},
                   {"updates", std::to_string(progress_.updates)},
                   {"best_update", std::to_string(progress_.best_update)},
                   {"seconds", FormatFixed(result.seconds, 1)}});
  return result;
}

}  // namespace

TrainingResult RunTrainHigh(const TrainHighOptions& options) {
  if (options.data_dir.empty()) throw UsageError("train-high needs --data DIR (a city folder)");
  if (options.low_dir.empty()) throw UsageError("train-high needs --low DIR (a train-low folder)");
  if (options.out_dir.empty()) throw UsageError("train-high needs --out DIR");
  RequireCompleteRun(options.low_dir, "--low", options.allow_incomplete);
  std::string label;
  TrainingMethod(options.method, &label);  // an unknown --method fails before any work
  HighTrainer trainer(options);
  return trainer.Run();
}

}  // namespace tsrl
