#include "learn/train_high.h"

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "core/eval/episode.h"
#include "core/eval/paired.h"
#include "core/infer/dispatch_model.h"
#include "core/infer/low_model.h"
#include "core/infer/weights.h"
#include "core/policy/heuristics.h"
#include "core/policy/learned_dispatch.h"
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
#include "learn/dispatch_net.h"
#include "learn/gae.h"
#include "learn/ppo.h"
#include "learn/training_log.h"

namespace tsrl {

namespace {

constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;

DispatchModelInfo InfoOf(const Config& c, const std::string& variant) {
  DispatchModelInfo info;
  info.variant = variant == "wo-sd" ? DispatchVariant::kSingleStage : DispatchVariant::kFactorised;
  info.embed = c.high.embed;
  info.hidden = c.high.hidden;
  info.head_hidden = c.high.head_hidden;
  info.heads = c.high.heads;
  return info;
}

// Observations stored for training: normalised features, masks and pair costs of many states.
struct ObsStore {
  int n = 0, m = 0;
  std::vector<float> uav, task, global, pair_cost;
  std::vector<uint8_t> uav_mask, task_mask, pair_mask;
  int size() const { return static_cast<int>(global.size() / kFg); }
  void Clear() {
    uav.clear(), task.clear(), global.clear(), pair_cost.clear();
    uav_mask.clear(), task_mask.clear(), pair_mask.clear();
  }
  // Appends `obs`, normalised with the given statistics.
  void Add(const DispatchObservation& obs, const RunningMeanStd& nu, const RunningMeanStd& nz,
           const RunningMeanStd& ng) {
    n = obs.num_uavs;
    m = obs.num_tasks;
    size_t at = uav.size();
    uav.insert(uav.end(), obs.uav.begin(), obs.uav.end());
    nu.Normalize(&uav[at], n);
    at = task.size();
    task.insert(task.end(), obs.task.begin(), obs.task.end());
    nz.Normalize(&task[at], m);
    at = global.size();
    global.insert(global.end(), obs.global.begin(), obs.global.end());
    ng.Normalize(&global[at], 1);
    for (float d : obs.added_distance_m)
      pair_cost.push_back(static_cast<float>(d / kPairCostScaleM));
    uav_mask.insert(uav_mask.end(), obs.uav_mask.begin(), obs.uav_mask.end());
    task_mask.insert(task_mask.end(), obs.task_mask.begin(), obs.task_mask.end());
    pair_mask.insert(pair_mask.end(), obs.pair_mask.begin(), obs.pair_mask.end());
  }
  DispatchBatch Tensors() {
    const int64_t b = size();
    auto bools = [](std::vector<uint8_t>& v, std::vector<int64_t> shape) {
      return torch::from_blob(v.data(), shape, torch::kUInt8).to(torch::kBool);
    };
    DispatchBatch t;
    t.uav = torch::from_blob(uav.data(), {b, n, kFu}, torch::kFloat32);
    t.task = torch::from_blob(task.data(), {b, m, kFz}, torch::kFloat32);
    t.global = torch::from_blob(global.data(), {b, kFg}, torch::kFloat32);
    t.pair_cost = torch::from_blob(pair_cost.data(), {b, n, m}, torch::kFloat32);
    t.uav_mask = bools(uav_mask, {b, n});
    t.task_mask = bools(task_mask, {b, m});
    t.pair_mask = bools(pair_mask, {b, n, m + 1});
    return t;
  }
};

DispatchBatch Select(const DispatchBatch& b, const torch::Tensor& index) {
  return {b.uav.index_select(0, index),       b.task.index_select(0, index),
          b.global.index_select(0, index),    b.uav_mask.index_select(0, index),
          b.task_mask.index_select(0, index), b.pair_mask.index_select(0, index),
          b.pair_cost.index_select(0, index)};
}

// One environment with its frozen velocity controller.
struct HighEnv {
  std::unique_ptr<SensingEnv> env;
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
                  const DispatchModel& model, int threads) {
  auto metrics = PlayEpisodes(
      source, config, episodes,
      [&] {
        return Components{std::make_unique<LearnedDispatcher>(model, /*sample=*/false),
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

DispatchNet MakeNet(const Config& c, const std::string& variant) {
  torch::manual_seed(DeriveSeed(c.high.train.seed, {HashString("high-init")}) & 0x7fffffffffffull);
  return DispatchNet(InfoOf(c, variant));
}

class HighTrainer {
 public:
  explicit HighTrainer(const TrainHighOptions& opt)
      : opt_(opt),
        config_(opt.config),
        lambda_shape_(opt.variant == "wo-sr" ? 0.0 : opt.config.reward.lambda_shape),
        source_(ScenarioSource::FromCityFolder(opt.config, opt.data_dir)),
        low_(LowModel::Load(opt.low_dir)),
        net_(MakeNet(opt.config, opt.variant)),
        ppo_(opt.config.high.ppo, net_->parameters(), opt.config.high.train.seed),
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
  void ValidateAndSelect(const std::function<void(const std::string&)>& write_model);

  const TrainHighOptions& opt_;
  Config config_;
  double lambda_shape_;
  ScenarioSource source_;
  LowModel low_;
  std::vector<Date> train_days_;
  std::vector<EpisodeKey> val_episodes_;
  DispatchNet net_;
  Ppo ppo_;
  RunningMeanStd norm_uav_, norm_task_, norm_global_;  // live statistics
  RunningMeanStd snap_uav_, snap_task_, snap_global_;  // what the rollout policy uses
  RewardScaler scaler_;
  Rng rng_;
  std::unique_ptr<DispatchModel> model_;
  std::vector<HighEnv> envs_;

  ObsStore obs_, boot_;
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
  h.open_row = -1;
  h.discount = 1;
  h.episode_return = 0;
}

void HighTrainer::Sync() {
  snap_uav_ = norm_uav_;
  snap_task_ = norm_task_;
  snap_global_ = norm_global_;
  WeightFile w;
  ExportDispatchNet(net_, snap_uav_, snap_task_, snap_global_, &w);
  model_ =
      std::make_unique<DispatchModel>(DispatchModel::FromWeights(w, InfoOf(config_, opt_.variant)));
}

void HighTrainer::Export(const std::string& path) {
  WeightFile w;
  ExportDispatchNet(net_, snap_uav_, snap_task_, snap_global_, &w);
  w.Save(path);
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
      env.BuildDispatchObservation(&h.obs);
      if (h.obs.any_valid) {
        MacroAction a = model_->Decide(h.obs, /*greedy=*/false, &rng_);
        const int row = obs_.size();
        obs_.Add(h.obs, snap_uav_, snap_task_, snap_global_);
        raw_uav_.insert(raw_uav_.end(), h.obs.uav.begin(), h.obs.uav.end());
        raw_task_.insert(raw_task_.end(), h.obs.task.begin(), h.obs.task.end());
        raw_global_.insert(raw_global_.end(), h.obs.global.begin(), h.obs.global.end());
        act_uav_.push_back(a.uav);
        act_key_.push_back(a.task == MacroAction::kNoTask ? 0 : a.task + 1);
        rew_.push_back(0.f);
        discounts_.push_back(static_cast<float>(gamma));
        next_.push_back(-1);
        term_.push_back(0);
        if (h.open_row >= 0) {
          next_[h.open_row] = row;
          discounts_[h.open_row] = static_cast<float>(h.discount);
        }
        h.open_row = row;
        h.discount = 1;
        env.ApplyDispatch(a, &h.obs);
        ++progress_.steps;
      }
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
    return net_->Evaluate(Select(all, index), uav.index_select(0, index),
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
      auto v = net_->Values(boot_.Tensors()).contiguous();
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
  ck.Module("net", *net_);
  ck.Normalizer("norm_uav", norm_uav_);
  ck.Normalizer("norm_task", norm_task_);
  ck.Normalizer("norm_global", norm_global_);
  ck.Normalizer("reward_norm", scaler_.stats());
  SaveTrainingState(&ck, ppo_, rng_, progress_);
  std::vector<double> returns, km;
  for (size_t e = 0; e < envs_.size(); ++e) {
    SaveEpisode(&ck, "env" + std::to_string(e), *envs_[e].env, nullptr);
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
  ck->Module("net", *net_);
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
    if (restore_from)
      RestoreEpisode(restore_from, "env" + std::to_string(e), source_, h.env.get(), nullptr,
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
  SensingFirstGreedy sfg;
  std::vector<DispatchObservation> seen;
  std::vector<MacroAction> taken;
  HighEnv h;
  InitEnv(&h);
  while (static_cast<int64_t>(seen.size()) < wanted) {
    const Date date = train_days_[rng.UniformInt(train_days_.size())];
    h.day = std::make_unique<DayScenario>(source_.Make(date, rng.UniformInt(1u << 30)));
    h.env->Reset(*h.day);
    while (!h.env->done() && static_cast<int64_t>(seen.size()) < wanted) {
      CheckInterrupt();
      h.env->BuildDispatchObservation(&h.obs);
      if (h.obs.any_valid) {
        MacroAction a = sfg.Decide(h.obs);
        seen.push_back(h.obs);
        taken.push_back(a);
        h.env->ApplyDispatch(a, &h.obs);
      }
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
  ObsStore store;
  std::vector<int64_t> uav, key;
  for (size_t k = 0; k < seen.size(); ++k) {
    store.Add(seen[k], snap_uav_, snap_task_, snap_global_);
    uav.push_back(taken[k].uav);
    key.push_back(taken[k].task == MacroAction::kNoTask ? 0 : taken[k].task + 1);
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
      PolicyEval e = net_->Evaluate(Select(all, index), uav_t.index_select(0, index),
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
  int agree = 0;
  for (size_t k = 0; k < seen.size(); ++k) {
    MacroAction a = model_->Decide(seen[k], /*greedy=*/true, nullptr);
    agree += a.uav == taken[k].uav && a.task == taken[k].task;
  }
  log::Info(
      "cloned SFG from {} decisions in {:.0f} s: cross-entropy {:.3f}, the greedy policy "
      "takes SFG's decision {:.1f} % of the time",
      n, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), last_loss,
      100.0 * agree / std::max<size_t>(1, seen.size()));
}

void HighTrainer::ValidateAndSelect(const std::function<void(const std::string&)>& write_model) {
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
    write_model("selected_update: " + std::to_string(progress_.updates) + "\nselected_step: " +
                std::to_string(progress_.steps) + "\nval_profit: " + FormatDouble(v.profit) + "\n");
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
  const std::string method = MethodOfVariant(opt_.variant);
  const std::string dispatcher = opt_.variant == "wo-sd" ? "wo-sd" : "tsrl";
  auto write_model = [&](const std::string& extra) {
    std::string low_dir = std::filesystem::absolute(opt_.low_dir).string();
    std::string y = "method: \"" + method + "\"\ndispatcher: " + dispatcher +
                    "\nspeed: learned\nlow_dir: \"" + low_dir +
                    "\"\nbaseline: false\nvariant: " + opt_.variant +
                    "\nembed: " + std::to_string(config_.high.embed) +
                    "\nhidden: " + std::to_string(config_.high.hidden) +
                    "\nhead_hidden: " + std::to_string(config_.high.head_hidden) +
                    "\nheads: " + std::to_string(config_.high.heads) +
                    "\ntrained_uavs: " + std::to_string(config_.uav.count) + "\ncity: \"" +
                    config_.city.name + "\"\n" + extra;
    WriteFileAtomically(JoinPath(opt_.out_dir, "model.yaml"), y);
  };

  // The starting policy is the first candidate of model selection: training must beat it.
  if (!resumed) ValidateAndSelect(write_model);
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
    if (progress_.updates % config_.high.train.eval_every == 0 || last)
      ValidateAndSelect(write_model);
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
                method.c_str(), static_cast<long long>(progress_.steps), progress_.updates,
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

std::string MethodOfVariant(const std::string& variant) {
  if (variant == "tsrl") return "TSRL";
  if (variant == "wo-sd") return "w/o SD";
  if (variant == "wo-sr") return "w/o SR";
  throw UsageError("--variant must be tsrl, wo-sd or wo-sr, not '" + variant + "'");
}

TrainingResult RunTrainHigh(const TrainHighOptions& options) {
  if (options.data_dir.empty()) throw UsageError("train-high needs --data DIR (a city folder)");
  if (options.low_dir.empty()) throw UsageError("train-high needs --low DIR (a train-low folder)");
  if (options.out_dir.empty()) throw UsageError("train-high needs --out DIR");
  RequireCompleteRun(options.low_dir, "--low", options.allow_incomplete);
  MethodOfVariant(options.variant);
  HighTrainer trainer(options);
  return trainer.Run();
}

}  // namespace tsrl
