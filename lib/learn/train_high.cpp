#include "learn/train_high.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <stdexcept>

#include "core/eval/episode.h"
#include "core/eval/paired.h"
#include "core/infer/low_model.h"
#include "core/infer/tsrl_model.h"
#include "core/infer/weights.h"
#include "core/plan/fork_lookahead.h"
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
#include "core/util/strings.h"
#include "learn/dispatch_learner.h"
#include "learn/learners.h"
#include "learn/ppo_run.h"
#include "learn/teacher.h"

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
  // With a clock, the time up to each decision (building the observation, applying the last
  // decision) counts as "collect: observation", the policy's as "collect: policy" and storing
  // the decision as "collect: recording".
  RecordingDispatcher(DispatchPolicy* policy, Rng* rng, Record record, PhaseClock* clock = nullptr)
      : policy_(policy), rng_(rng), record_(std::move(record)), clock_(clock) {}
  MacroAction Decide(const DispatchObservation& obs) override {
    Mark("collect: observation");
    MacroAction a = policy_->Decide(obs, /*greedy=*/false, rng_);
    Mark("collect: policy");
    for (const InnerDecision& d : policy_->TakeInnerDecisions())
      record_(obs, d.uav, d.key, d.context);
    if (!a.is_stop()) record_(obs, a.uav, KeyOf(a), ContextOf(*policy_, a));
    Mark("collect: recording");
    return a;
  }
  bool WantsAnother() const override { return policy_->WantsAnother(); }

 private:
  void Mark(std::string_view phase) {
    if (clock_) clock_->Mark(phase);
  }

  DispatchPolicy* policy_;
  Rng* rng_;
  Record record_;
  PhaseClock* clock_;
};

// Behaviour cloning's dispatcher: the teacher (SFG or Rollout) decides on each observation,
// the policy says which decision of its own that demonstrates (DispatchPolicy::Imitate), and
// that is recorded and played. The teachers have no inner decisions to demonstrate.
class ImitatingDispatcher : public Dispatcher {
 public:
  ImitatingDispatcher(DispatchPolicy* policy, DemonstrationTeacher* teacher, Record record)
      : policy_(policy), teacher_(teacher), record_(std::move(record)) {}
  MacroAction Decide(const DispatchObservation& obs) override {
    MacroAction a = policy_->Imitate(obs, teacher_->Label(obs));
    policy_->TakeInnerDecisions();
    if (!a.is_stop()) record_(obs, a.uav, KeyOf(a), ContextOf(*policy_, a));
    return a;
  }
  bool WantsAnother() const override { return policy_->WantsAnother(); }

 private:
  DispatchPolicy* policy_;
  DemonstrationTeacher* teacher_;
  Record record_;
};

// A DAgger round's dispatcher: the policy plays (sampling, as PPO's rollouts do) and the
// teacher labels the states it reaches. Only a macro step's first decision is labelled: that
// is where the teachers decide, and between macro steps a policy's episode state can be saved
// and restored around the Imitate call that says what the teacher's decision demonstrates.
class RelabellingDispatcher : public Dispatcher {
 public:
  RelabellingDispatcher(DispatchPolicy* policy, DemonstrationTeacher* teacher, Rng* rng,
                        Record record)
      : policy_(policy), teacher_(teacher), rng_(rng), record_(std::move(record)) {}
  MacroAction Decide(const DispatchObservation& obs) override {
    if (obs.decision == 0) {
      ByteWriter state;
      policy_->SaveState(&state);
      const MacroAction label = policy_->Imitate(obs, teacher_->Label(obs));
      policy_->TakeInnerDecisions();
      if (!label.is_stop()) record_(obs, label.uav, KeyOf(label), ContextOf(*policy_, label));
      ByteReader back(state.bytes(), "the policy's episode state");
      policy_->LoadState(&back);
    }
    const MacroAction a = policy_->Decide(obs, /*greedy=*/false, rng_);
    policy_->TakeInnerDecisions();
    return a;
  }
  bool WantsAnother() const override { return policy_->WantsAnother(); }

 private:
  DispatchPolicy* policy_;
  DemonstrationTeacher* teacher_;
  Rng* rng_;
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

// The teacher's decisions for behaviour cloning, each as the method would make it, with the
// observation it was made on and its row context.
struct Demonstrations {
  std::vector<DispatchObservation> observations;
  std::vector<MacroAction> decisions;
  std::vector<std::vector<float>> contexts;
  int64_t size() const { return static_cast<int64_t>(observations.size()); }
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
  double episode_return = 0;
  double km = 0;  // ground distance flown, for the curve's energy per km
  // high.train.advantage = branch: forks of this environment's episode, on its own day.
  std::unique_ptr<ForkingLookahead> branches;
};

// Plays K micro steps (fewer at the day's end) with the velocity controller.
void RunMacroStep(HighEnv& h, int k) {
  SensingEnv& env = *h.env;
  for (int s = 0; s < k && !env.done(); ++s) {
    FlyMicroStep(env, *h.low, &h.speed_obs, &h.fractions, &h.airspeed);
    for (int i = 0; i < env.num_uavs(); ++i) h.km += env.uav_step(i).distance_m / 1000;
  }
}

StageSpec HighSpec(const Config& c) {
  StageSpec s = SpecOf(c.high.train, c.high.ppo, "train-high", "decisions", "high.train.seed");
  s.agents = c.high.train.num_envs;  // one decision stream per environment
  s.discounted = true;  // a decision's transition spans the macro steps until the next one
  // Per update: the mean macro reward, the day's J, and of the rollout's decisions the share
  // that hold (the null action) and the share SFG would have made on the same observation.
  s.curve_columns = {"macro_reward", "profit", "null_rate", "sfg_agreement"};
  s.val_columns = {
      {"orders_done", 2, [](const EpisodeMetrics& m) { return double(m.orders_done); }},
      {"sensing_done", 2, [](const EpisodeMetrics& m) { return double(m.sensing_done); }},
      {"energy_kwh", 3, [](const EpisodeMetrics& m) { return m.energy_j / 3.6e6; }},
  };
  s.reference = "sfg";  // what every start clones, and the baseline to beat
  return s;
}

// The method's network, initialised from the training seed.
std::unique_ptr<DispatchLearner> MakeSeededLearner(const Config& c, const LearnedMethod& method) {
  SeedNetworkInit(c.high.train.seed, "high-init");
  return MakeLearner(method, c);
}

class HighTrainer : public PpoRun {
 public:
  HighTrainer(const TrainHighOptions& opt, const LearnedMethod& method)
      : PpoRun(opt.config, HighSpec(opt.config), {opt.data_dir, opt.out_dir, opt.resume, opt.run}),
        method_(method),
        low_dir_(opt.low_dir),
        data_dir_(opt.data_dir),
        teacher_memo_(opt.teacher_memo),
        low_(LowModel::Load(opt.low_dir)),
        learner_(MakeSeededLearner(opt.config, method_)),
        norm_uav_(kFu),
        norm_task_(kFz),
        norm_global_(kFg),
        card_(CardFor(method_, config_)),
        branch_rng_(DeriveSeed(opt.config.high.train.seed, {HashString("branch-draws")})) {
    card_.low_dir = std::filesystem::absolute(opt.low_dir).string();
    card_.architecture = learner_->Architecture();
    if (opt.config.high.train.kl_to_clone > 0 && opt.config.high.train.init != HighInit::kSfg)
      throw UsageError(
          "high.train.kl_to_clone anchors the policy to its clone: it needs high.train.init = "
          "sfg (or high.train.kl_to_clone = 0)");
    if (branching() && !method_.one_decision_per_step)
      throw UsageError("high.train.advantage = branch credits the one decision of a macro step; " +
                       method_.label + " makes several per step: use high.train.advantage = gae");
  }

 private:
  torch::nn::Module& network() override { return learner_->module(); }
  std::string network_key() const override { return "net"; }
  void Start() override {
    if (config_.high.train.init == HighInit::kSfg) CloneTeacher();
    if (config_.high.train.kl_to_clone > 0) {
      ppo().SetAnchor(config_.high.train.kl_to_clone);
      log::Info("every update is pulled towards the clone: {} x KL(policy || clone)",
                FormatDouble(config_.high.train.kl_to_clone));
    }
    if (branching())
      log::Info(
          "advantages by branching: each decision against {}, every branch played by "
          "the greedy policy to {} on the episode's own day",
          hold_and_sfg()
              ? std::string("holding and SFG's choice")
              : std::to_string(config_.high.train.branch_draws) + " other draws of the policy",
          config_.high.train.branch_horizon_min > 0
              ? FormatDouble(config_.high.train.branch_horizon_min) + " min"
              : std::string("the day's end"));
  }
  void Restore(CheckpointReader& ck) override;
  void Save(CheckpointWriter* ck) const override;
  void SetUpEnvs(CheckpointReader* restore_from) override;
  void Sync() override;
  int Collect() override;
  EvaluateFn Evaluator(int rows) override;
  std::vector<float> BootstrapValues() override;
  std::vector<EpisodeMetrics> PlayValidation() override;
  std::vector<EpisodeMetrics> PlayReference() override { return PlaySfg(val_episodes()); }
  // high.train.confirm_seeds: policy.bin, start_policy.bin and SFG on unseen val episodes.
  std::map<std::string, std::string> Confirm() override;
  // `episodes` with a dispatcher from `make_dispatcher` (one per worker) over the frozen
  // velocity controller, as every validation, reference and confirmation plays them.
  std::vector<EpisodeMetrics> PlayUnderController(
      const std::vector<EpisodeKey>& episodes,
      const std::function<std::unique_ptr<Dispatcher>()>& make_dispatcher);
  std::vector<EpisodeMetrics> PlaySfg(const std::vector<EpisodeKey>& episodes);
  std::vector<EpisodeMetrics> PlayPolicyFile(const std::string& path,
                                             const std::vector<EpisodeKey>& episodes);
  void KeepPolicy(const Validation& v) override;
  void ExportPolicy(const std::string& path) override;
  CurveWindow TakeCurveWindow() override;
  std::string Summary(const TrainingResult& result, bool resumed) override;
  std::map<std::string, std::string> ManifestFacts() const override {
    return {{"method", method_.name}};
  }
  RunIdentity Identity() const override {
    return {{"method", method_.name}, {"low", LowFingerprint(low_dir_)}};
  }

  void ResetEnv(int e);
  // A simulator flown by the frozen velocity controller, before its first day.
  void InitEnv(HighEnv* h) const;
  // Plays one macro step of environment e with the rollout policy, storing its decisions.
  void PlayMacroStep(int e);
  // The day of environment e ended: its open transition is terminal or bootstraps
  // (high.train.day_end).
  void EndDay(int e);
  void Bootstrap(int e);
  // Stores a decision of environment e (its observation before the decision is applied).
  void RecordDecision(int e, const DispatchObservation& obs, int uav, int64_t key,
                      const std::vector<float>& context);
  // Behaviour cloning (high.train.init = sfg): the network learns the teacher's decisions
  // (high.train.teacher: SFG's, or the Rollout planner's), then, for high.train.dagger_rounds,
  // the teacher's decisions in the states the clone itself reaches, before PPO starts from it.
  void CloneTeacher();
  std::unique_ptr<DemonstrationTeacher> MakeTeacher();
  Demonstrations Demonstrate(DemonstrationTeacher* teacher, Rng* rng);
  // The teacher's labels of `decisions` more states the current clone reaches (DAgger).
  void Relabel(DemonstrationTeacher* teacher, int64_t decisions, Rng* rng, Demonstrations* demos);
  double FitDemonstrations(const Demonstrations& demos, Rng* rng);
  double Agreement(const Demonstrations& demos);

  const LearnedMethod& method_;
  std::string low_dir_, data_dir_, teacher_memo_;
  LowModel low_;
  std::unique_ptr<DispatchLearner> learner_;
  RunningMeanStd norm_uav_, norm_task_, norm_global_;  // live statistics
  RunningMeanStd snap_uav_, snap_task_, snap_global_;  // what the rollout policy uses
  std::unique_ptr<DispatchPolicy> model_;  // the rollout policy (snapshot of the learner)
  ModelCard card_;                         // model.yaml, completed by model selection
  std::vector<HighEnv> envs_;

  // The rollout beside the transition store: observations and decisions per row, bootstrap
  // states, and this rollout's raw rows for the statistics.
  ObservationStore obs_, boot_;
  std::vector<int64_t> act_uav_, act_key_;
  std::vector<float> raw_uav_, raw_task_, raw_global_;

  // The curve's window.
  double reward_sum_ = 0;
  int reward_n_ = 0;
  double day_return_sum_ = 0, day_profit_sum_ = 0, day_energy_ = 0, day_km_ = 0;
  int days_done_ = 0, day_orders_ = 0, day_late_ = 0;
  int window_decisions_ = 0, window_nulls_ = 0, window_sfg_agree_ = 0;
  SensingFirstGreedy sfg_;  // what SFG would decide on each rollout observation

  // high.train.advantage = branch: each stored row's credit, and the stream of the other draws.
  bool branching() const { return config_.high.train.advantage == Advantage::kBranch; }
  bool hold_and_sfg() const {
    return config_.high.train.branch_baseline == BranchBaseline::kHoldAndSfg;
  }
  // The rollout's sampled decision on obs of environment e against branch_draws other draws
  // of the policy (a leave-one-out baseline) or against holding and `sfg` (SFG's choice), each
  // branch played on by the greedy policy: the sampled one's J minus the others' mean. Neither
  // baseline depends on the sampled action, so the estimate is unbiased.
  float BranchAdvantage(int e, const DispatchObservation& obs, MacroAction sampled,
                        MacroAction sfg);
  void ReplaceAdvantages(std::vector<float>* advantages) override;
  // Every 8th decision of a one-decision-per-step method, scored again by the acting copy
  // (inner decisions such as DyPS's roles are not MacroActions, so those methods are not
  // checked here; the conformance test holds every method's two forwards together).
  const BehaviourLogProbs* CollectedLogProbs() const override { return &behaviour_logp_; }
  BehaviourLogProbs behaviour_logp_;
  std::vector<float> branch_adv_;
  Rng branch_rng_;
  std::vector<MacroAction> branch_firsts_, unique_firsts_;
  std::vector<size_t> branch_slot_;  // each of branch_firsts_ in unique_firsts_
  std::vector<double> branch_values_;
  // Since the last update, for the log.
  int64_t branch_compared_ = 0, branch_forks_ = 0, branch_all_same_ = 0;
};

void HighTrainer::ResetEnv(int e) {
  HighEnv& h = envs_[e];
  h.day = DrawTrainDay(&rng());
  h.env->Reset(*h.day);
  if (h.branches) h.branches->Start(h.day->seed);
  if (h.policy) h.policy->Reset(h.day->seed);
  h.episode_return = 0;
}

float HighTrainer::BranchAdvantage(int e, const DispatchObservation& obs, MacroAction sampled,
                                   MacroAction sfg) {
  HighEnv& h = envs_[e];
  if (obs.decision != 0) throw std::logic_error("branch advantages: a second decision in a step");
  branch_firsts_.assign(1, sampled);
  if (hold_and_sfg()) {
    // Holding is the null action of any UAV (a no-op); SFG may hold too.
    const MacroAction hold{sampled.uav, MacroAction::kNoTask};
    if (sfg.uav < 0 || sfg.task == MacroAction::kNoTask) sfg = hold;
    branch_firsts_.push_back(hold);
    branch_firsts_.push_back(sfg);
  } else {
    for (int k = 0; k < config_.high.train.branch_draws; ++k)
      branch_firsts_.push_back(h.policy->Decide(obs, /*greedy=*/false, &branch_rng_));
    h.policy->TakeInnerDecisions();
  }
  // Equal decisions are played once (the simulator is deterministic given the day and seed).
  auto same = [](MacroAction a, MacroAction b) {
    return a.task == b.task && (a.uav == b.uav || a.task == MacroAction::kNoTask);
  };
  unique_firsts_.clear();
  branch_slot_.resize(branch_firsts_.size());
  for (size_t k = 0; k < branch_firsts_.size(); ++k) {
    size_t u = 0;
    while (u < unique_firsts_.size() && !same(unique_firsts_[u], branch_firsts_[k])) ++u;
    if (u == unique_firsts_.size()) unique_firsts_.push_back(branch_firsts_[k]);
    branch_slot_[k] = u;
  }
  branch_values_.resize(unique_firsts_.size());
  LookaheadQuery query;
  query.firsts = unique_firsts_;
  h.branches->Evaluate(query, branch_values_);
  branch_all_same_ += unique_firsts_.size() == 1;
  branch_compared_ += static_cast<int64_t>(branch_firsts_.size());
  branch_forks_ += static_cast<int64_t>(unique_firsts_.size());
  double others = 0;
  for (size_t k = 1; k < branch_firsts_.size(); ++k) others += branch_values_[branch_slot_[k]];
  return static_cast<float>(branch_values_[0] - others / double(branch_firsts_.size() - 1));
}

void HighTrainer::ReplaceAdvantages(std::vector<float>* advantages) {
  if (!branching()) return;
  if (branch_adv_.size() != advantages->size())
    throw std::logic_error("branch advantages: one per stored row");
  *advantages = branch_adv_;
  log::Debug(
      "branch advantages: {} decisions, {} branches compared, {} played, {} with every "
      "compared action the sampled one (advantage 0)",
      branch_adv_.size(), branch_compared_, branch_forks_, branch_all_same_);
  branch_compared_ = branch_forks_ = branch_all_same_ = 0;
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
    if (h.branches) h.branches->DropBases();  // the branches play the new policy
  }
}

void HighTrainer::ExportPolicy(const std::string& path) {
  WeightFile w;
  learner_->ExportWeights(&w);
  ExportNormalizers(snap_uav_, snap_task_, snap_global_, &w);
  w.Save(path);
}

void HighTrainer::RecordDecision(int e, const DispatchObservation& obs, int uav, int64_t key,
                                 const std::vector<float>& context) {
  const MacroAction sampled{uav, int(key) - 1};
  const MacroAction sfg = sfg_.Decide(obs);  // for the branches and the agreement
  if (method_.one_decision_per_step && act_uav_.size() % 8 == 0)
    behaviour_logp_.emplace_back(static_cast<int>(act_uav_.size()),
                                 static_cast<float>(envs_[e].policy->LogProb(obs, sampled)));
  if (branching()) branch_adv_.push_back(BranchAdvantage(e, obs, sampled, sfg));
  transitions().Open(e);
  obs_.Add(obs, snap_uav_, snap_task_, snap_global_, context);
  raw_uav_.insert(raw_uav_.end(), obs.uav.begin(), obs.uav.end());
  raw_task_.insert(raw_task_.end(), obs.task.begin(), obs.task.end());
  raw_global_.insert(raw_global_.end(), obs.global.begin(), obs.global.end());
  act_uav_.push_back(uav);
  act_key_.push_back(key);
  ++window_decisions_;
  window_nulls_ += key == 0;
  window_sfg_agree_ += sfg.uav == uav && KeyOf(sfg) == key;
}

void HighTrainer::EndDay(int e) {
  if (config_.high.train.day_end == DayEnd::kBootstrap || !transitions().is_open(e))
    return Bootstrap(e);
  transitions().Terminate(e);  // nothing after the day counts in J
}

void HighTrainer::Bootstrap(int e) {
  if (!transitions().is_open(e)) return;
  HighEnv& h = envs_[e];
  h.env->BuildDispatchObservation(&h.obs);
  boot_.Add(h.obs, snap_uav_, snap_task_, snap_global_);
  transitions().Bootstrap(e);
}

void HighTrainer::PlayMacroStep(int e) {
  HighEnv& h = envs_[e];
  SensingEnv& env = *h.env;
  RecordingDispatcher rollout(
      h.policy.get(), &rng(),
      [&](const DispatchObservation& obs, int uav, int64_t key, const std::vector<float>& context) {
        RecordDecision(e, obs, uav, key, context);
      },
      &clock());
  PlayDispatchStep(env, rollout, &h.obs);
  clock().Mark("collect: observation");  // applying the last decision
  MacroRewardMeter meter(config_, config_.reward.lambda_shape);
  meter.Begin(env);
  const double energy_before = env.metrics().energy_j;
  const double km_before = h.km;
  RunMacroStep(h, config_.sim.K);
  clock().Mark("collect: flight");  // K micro steps under the velocity controller
  day_km_ += h.km - km_before;
  const double r = meter.End(env).total();
  h.episode_return += r;
  day_energy_ += env.metrics().energy_j - energy_before;
  if (transitions().is_open(e)) {
    transitions().AddReward(e, ScaleReward(e, r, env.done()));
    reward_sum_ += r;
    ++reward_n_;
  }
  if (!env.done()) return;
  EndDay(e);
  const EpisodeMetrics& m = env.metrics();
  day_return_sum_ += h.episode_return;
  day_profit_sum_ += m.profit;
  day_orders_ += m.orders_done;
  day_late_ += m.orders_late;
  ++days_done_;
  ResetEnv(e);
}

int HighTrainer::Collect() {
  transitions().Clear();
  obs_.Clear();
  boot_.Clear();
  act_uav_.clear();
  act_key_.clear();
  behaviour_logp_.clear();
  branch_adv_.clear();
  raw_uav_.clear();
  raw_task_.clear();
  raw_global_.clear();
  while (transitions().rows() < spec_.ppo.rollout) {
    CheckInterrupt();
    for (size_t e = 0; e < envs_.size(); ++e) PlayMacroStep(static_cast<int>(e));
  }
  for (size_t e = 0; e < envs_.size(); ++e) Bootstrap(static_cast<int>(e));
  // The statistics take this rollout's observations for the next one, except while only the
  // critic is fitted: then the acting policy stays exactly the clone.
  if (progress().updates >= spec_.ppo.critic_warmup_updates) {
    norm_uav_.Update(raw_uav_.data(), static_cast<int>(raw_uav_.size() / kFu));
    norm_task_.Update(raw_task_.data(), static_cast<int>(raw_task_.size() / kFz));
    norm_global_.Update(raw_global_.data(), static_cast<int>(raw_global_.size() / kFg));
  }
  return transitions().rows();
}

EvaluateFn HighTrainer::Evaluator(int rows) {
  DispatchBatch all = obs_.Tensors();
  auto uav = torch::from_blob(act_uav_.data(), {rows}, torch::kInt64);
  auto key = torch::from_blob(act_key_.data(), {rows}, torch::kInt64);
  return [this, all, uav, key](const torch::Tensor& index) {
    return learner_->Evaluate(SelectRows(all, index), uav.index_select(0, index),
                              key.index_select(0, index));
  };
}

std::vector<float> HighTrainer::BootstrapValues() {
  torch::NoGradGuard no_grad;
  auto v = learner_->Values(boot_.Tensors()).contiguous();
  return std::vector<float>(v.data_ptr<float>(), v.data_ptr<float>() + boot_.size());
}

void HighTrainer::Save(CheckpointWriter* ck) const {
  ck->Normalizer("norm_uav", norm_uav_);
  ck->Normalizer("norm_task", norm_task_);
  ck->Normalizer("norm_global", norm_global_);
  std::vector<double> returns, km;
  for (size_t e = 0; e < envs_.size(); ++e) {
    PolicyEpisodeState policy(envs_[e].policy.get());
    SaveEpisode(ck, "env" + std::to_string(e), *envs_[e].env, &policy);
    returns.push_back(envs_[e].episode_return);
    km.push_back(envs_[e].km);
  }
  if (branching()) ck->RngState("branch_rng", branch_rng_);
  // The clone the updates are pulled towards (the network itself has moved on).
  if (ppo().anchored()) ck->Tensor("anchor", ppo().anchor());
  SaveDoubles(ck, "episode_returns", returns);
  SaveDoubles(ck, "episode_km", km);
  SaveDoubles(ck, "day_sums",
              {day_return_sum_, day_profit_sum_, double(days_done_), double(day_orders_),
               double(day_late_)});
}

void HighTrainer::Restore(CheckpointReader& ck) {
  ck.Normalizer("norm_uav", &norm_uav_);
  ck.Normalizer("norm_task", &norm_task_);
  ck.Normalizer("norm_global", &norm_global_);
  if (branching()) ck.RngState("branch_rng", &branch_rng_);
  if (config_.high.train.kl_to_clone > 0)
    ppo().RestoreAnchor(ck.Tensor("anchor"), config_.high.train.kl_to_clone);
  std::vector<double> sums = RestoreDoubles(&ck, "day_sums", 5);
  day_return_sum_ = sums[0];
  day_profit_sum_ = sums[1];
  days_done_ = static_cast<int>(sums[2]);
  day_orders_ = static_cast<int>(sums[3]);
  day_late_ = static_cast<int>(sums[4]);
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
    if (branching()) {
      // Branches see the episode's own day (training may; the policy still decides from its
      // observation), each played on by the greedy current policy under the frozen controller.
      PlanSpec spec;
      spec.future = FutureKind::kClairvoyant;
      spec.horizon_min = config_.high.train.branch_horizon_min;
      spec.make_base = [this] {
        return std::make_unique<LearnedDispatcher>(model_->Clone(), /*sample=*/false);
      };
      h.branches = std::make_unique<ForkingLookahead>(
          config_, h.env.get(), std::move(spec),
          PlanningResources{&source_,
                            [this] { return std::make_unique<LearnedSpeedController>(low_); },
                            nullptr});
    }
    PolicyEpisodeState policy(h.policy.get());
    if (restore_from) {
      RestoreEpisode(restore_from, "env" + std::to_string(e), source_, h.env.get(), &policy,
                     &h.day);
      if (h.branches) h.branches->Start(h.day->seed);
    } else {
      ResetEnv(static_cast<int>(e));
    }
  }
  if (!restore_from) return;
  std::vector<double> returns = RestoreDoubles(restore_from, "episode_returns", envs_.size());
  std::vector<double> km = RestoreDoubles(restore_from, "episode_km", envs_.size());
  for (size_t e = 0; e < envs_.size(); ++e) {
    envs_[e].episode_return = returns[e];
    envs_[e].km = km[e];
  }
}

// Stores a demonstrated decision in `demos`.
Record DemonstrationRecord(Demonstrations* demos) {
  return [demos](const DispatchObservation& obs, int uav, int64_t key,
                 const std::vector<float>& context) {
    demos->observations.push_back(obs);
    demos->decisions.push_back({uav, static_cast<int>(key) - 1});
    demos->contexts.push_back(context);
  };
}

std::unique_ptr<DemonstrationTeacher> HighTrainer::MakeTeacher() {
  const bool rollout = config_.high.train.teacher == Teacher::kRollout;
  return std::make_unique<DemonstrationTeacher>(
      config_, &source_, low_, rollout ? LowFingerprint(low_dir_) : "",
      rollout ? CityDigest(data_dir_) : "", teacher_memo_, /*pool=*/nullptr);
}

// Plays the teacher's episodes until there are enough demonstrations, each decision as this
// method would make it.
Demonstrations HighTrainer::Demonstrate(DemonstrationTeacher* teacher, Rng* rng) {
  Demonstrations demos;
  ImitatingDispatcher demo(model_.get(), teacher, DemonstrationRecord(&demos));
  const int64_t wanted = config_.high.train.bc_decisions;
  HighEnv h;
  InitEnv(&h);
  while (demos.size() < wanted) {
    h.day = DrawTrainDay(rng);
    h.env->Reset(*h.day);
    teacher->StartDay(h.env.get(), h.day->seed);
    model_->Reset(h.day->seed);
    while (!h.env->done() && demos.size() < wanted) {
      CheckInterrupt();
      PlayDispatchStep(*h.env, demo, &h.obs);
      RunMacroStep(h, config_.sim.K);
    }
  }
  return demos;
}

void HighTrainer::Relabel(DemonstrationTeacher* teacher, int64_t decisions, Rng* rng,
                          Demonstrations* demos) {
  const int64_t wanted = demos->size() + decisions;
  std::unique_ptr<DispatchPolicy> policy = model_->Clone();
  RelabellingDispatcher play(policy.get(), teacher, rng, DemonstrationRecord(demos));
  HighEnv h;
  InitEnv(&h);
  while (demos->size() < wanted) {
    h.day = DrawTrainDay(rng);
    h.env->Reset(*h.day);
    teacher->StartDay(h.env.get(), h.day->seed);
    policy->Reset(h.day->seed);
    while (!h.env->done() && demos->size() < wanted) {
      CheckInterrupt();
      PlayDispatchStep(*h.env, play, &h.obs);
      RunMacroStep(h, config_.sim.K);
    }
  }
}

// Minimises the cross-entropy of the demonstrated decisions; returns the last epoch's.
double HighTrainer::FitDemonstrations(const Demonstrations& demos, Rng* rng) {
  ObservationStore store;
  std::vector<int64_t> uav, key;
  for (int64_t k = 0; k < demos.size(); ++k) {
    store.Add(demos.observations[k], snap_uav_, snap_task_, snap_global_, demos.contexts[k]);
    uav.push_back(demos.decisions[k].uav);
    key.push_back(KeyOf(demos.decisions[k]));
  }
  DispatchBatch all = store.Tensors();
  auto uav_t = torch::from_blob(uav.data(), {int64_t(uav.size())}, torch::kInt64);
  auto key_t = torch::from_blob(key.data(), {int64_t(key.size())}, torch::kInt64);
  const int64_t n = demos.size();
  const int64_t batch = std::max(1, config_.high.ppo.rollout / config_.high.ppo.minibatches);
  FlatAdam& adam = ppo().optimizer();
  adam.set_lr(config_.high.ppo.lr);
  double last_loss = 0;
  for (int epoch = 0; epoch < config_.high.train.bc_epochs; ++epoch) {
    std::vector<int64_t> order(n);
    for (int64_t k = 0; k < n; ++k) order[k] = k;
    for (int64_t k = n - 1; k > 0; --k) std::swap(order[k], order[rng->UniformInt(k + 1)]);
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
    log::Debug("cloning: epoch {} of {}, cross-entropy {:.4f}", epoch + 1,
               config_.high.train.bc_epochs, last_loss);
  }
  // PPO starts with fresh optimiser moments: the cloning's are not its gradients.
  adam.first_moment().zero_();
  adam.second_moment().zero_();
  adam.set_steps(0);
  return last_loss;
}

// The share of demonstrations the greedy policy now makes itself, replayed in order so a
// method's state within a macro step evolves as it did.
double HighTrainer::Agreement(const Demonstrations& demos) {
  int agree = 0;
  model_->Reset(0);
  for (int64_t k = 0; k < demos.size(); ++k) {
    MacroAction a = model_->Decide(demos.observations[k], /*greedy=*/true, nullptr);
    model_->TakeInnerDecisions();
    agree += a.uav == demos.decisions[k].uav && a.task == demos.decisions[k].task;
  }
  return double(agree) / std::max<int64_t>(1, demos.size());
}

void HighTrainer::CloneTeacher() {
  clock().Mark("start");
  const auto t0 = std::chrono::steady_clock::now();
  // The SFG teacher keeps the stream its clones were drawn from before there was a choice.
  Rng rng(DeriveSeed(config_.high.train.seed, {HashString("clone-sfg")}));
  const std::unique_ptr<DemonstrationTeacher> teacher = MakeTeacher();
  Sync();  // the policy that says how this method would make each demonstrated decision
  Demonstrations demos = Demonstrate(teacher.get(), &rng);
  const int64_t own = demos.size();
  clock().Mark("start: demonstrations");
  // The observation statistics start from the teacher's states, as PPO's rollouts would have them.
  for (const auto& o : demos.observations) {
    norm_uav_.Update(o.uav.data(), o.num_uavs);
    norm_task_.Update(o.task.data(), o.num_tasks);
    norm_global_.Update(o.global.data(), 1);
  }
  Sync();
  double loss = FitDemonstrations(demos, &rng);
  Sync();
  clock().Mark("start: cloning");
  for (int round = 1; round <= config_.high.train.dagger_rounds; ++round) {
    Relabel(teacher.get(), config_.high.train.dagger_decisions, &rng, &demos);
    clock().Mark("start: demonstrations");
    loss = FitDemonstrations(demos, &rng);
    Sync();
    clock().Mark("start: cloning");
    log::Info("DAgger round {} of {}: {} decisions in all, cross-entropy {:.3f}", round,
              config_.high.train.dagger_rounds, demos.size(), loss);
  }
  const std::string memo = teacher->memo_path().empty()
                               ? ""
                               : fmt::format(" ({} of {} labels from {})", teacher->memo_hits(),
                                             teacher->labels(), teacher->memo_path());
  log::Info(
      "cloned {} from {} decisions{} in {:.0f} s{}: cross-entropy {:.3f}, the greedy policy "
      "takes the teacher's decision {:.1f} % of the time in its own demonstrations",
      teacher->name(), own,
      demos.size() > own ? fmt::format(" and {} of its own states", demos.size() - own) : "",
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), memo, loss,
      100.0 * Agreement(demos));
  clock().Mark("start: cloning agreement");  // replaying the demonstrations greedily
}

std::vector<EpisodeMetrics> HighTrainer::PlayUnderController(
    const std::vector<EpisodeKey>& episodes,
    const std::function<std::unique_ptr<Dispatcher>()>& make_dispatcher) {
  return PlayEpisodes(
      source_, config_, episodes,
      [&] {
        return Components{make_dispatcher(), std::make_unique<LearnedSpeedController>(low_)};
      },
      threads());
}

std::vector<EpisodeMetrics> HighTrainer::PlayValidation() {
  return PlayUnderController(val_episodes(), [&] {
    return std::make_unique<LearnedDispatcher>(model_->Clone(), /*sample=*/false);
  });
}

std::vector<EpisodeMetrics> HighTrainer::PlaySfg(const std::vector<EpisodeKey>& episodes) {
  return PlayUnderController(episodes, [] { return std::make_unique<SensingFirstGreedy>(); });
}

std::vector<EpisodeMetrics> HighTrainer::PlayPolicyFile(const std::string& path,
                                                        const std::vector<EpisodeKey>& episodes) {
  const WeightFile weights = WeightFile::Load(path);
  return PlayUnderController(episodes, [&] {
    return std::make_unique<LearnedDispatcher>(method_.load(weights, card_), /*sample=*/false);
  });
}

std::map<std::string, std::string> HighTrainer::Confirm() {
  const int extra = config_.high.train.confirm_seeds;
  if (extra <= 0) return {};
  // The val days of selection, with seeds it never played.
  std::vector<EpisodeKey> episodes;
  std::vector<Date> days;
  for (const EpisodeKey& k : val_episodes())
    if (days.empty() || days.back() != k.date) days.push_back(k.date);
  for (const Date& d : days)
    for (int s = 0; s < extra; ++s)
      episodes.push_back({d, static_cast<uint64_t>(config_.high.train.val_seeds + s)});
  const std::vector<double> kept =
      Profits(PlayPolicyFile(JoinPath(out_dir(), "policy.bin"), episodes));
  const std::vector<double> start =
      Profits(PlayPolicyFile(JoinPath(out_dir(), "start_policy.bin"), episodes));
  const std::vector<double> sfg = Profits(PlaySfg(episodes));
  const PairedDelta vs_start = ComparePaired(start, kept), vs_sfg = ComparePaired(sfg, kept);
  log::Info(
      "confirmation on {} val episodes selection never saw: the kept policy (update {}) {} "
      "vs the start, {} vs SFG",
      episodes.size(), progress().best_update, FormatRelative(vs_start), FormatRelative(vs_sfg));
  auto text = [](const PairedDelta& d) {
    return fmt::format("{:.6f} [{:.6f}, {:.6f}]", d.relative(), d.relative_low(),
                       d.relative_high());
  };
  return {{"confirm_episodes", std::to_string(episodes.size())},
          {"confirm_delta_vs_start", text(vs_start)},
          {"confirm_delta_vs_sfg", text(vs_sfg)}};
}

void HighTrainer::KeepPolicy(const Validation& v) {
  ExportPolicy(JoinPath(out_dir(), "policy.bin"));
  // The start's weights, which the confirmation compares the kept policy with.
  if (progress().updates == 0) ExportPolicy(JoinPath(out_dir(), "start_policy.bin"));
  card_.selected_update = progress().updates;
  card_.selected_step = progress().steps;
  card_.val_profit = v.profit;
  WriteModelCard(out_dir(), card_);
}

CurveWindow HighTrainer::TakeCurveWindow() {
  CurveWindow w;
  const double day_profit = days_done_ ? day_profit_sum_ / days_done_ : 0;
  w.episode_return = days_done_ ? day_return_sum_ / days_done_ : 0;
  w.energy_per_km = day_km_ > 0 ? day_energy_ / day_km_ : 0;
  w.late_rate = day_orders_ ? double(day_late_) / day_orders_ : 0;
  const double decisions = std::max(1, window_decisions_);
  w.columns = {{reward_n_ ? reward_sum_ / reward_n_ : 0, 3},
               {day_profit, 2},
               {window_nulls_ / decisions, 4},
               {window_sfg_agree_ / decisions, 4}};
  window_decisions_ = window_nulls_ = window_sfg_agree_ = 0;
  if (day_profit != 0) w.note = fmt::format("day profit {:.0f}", day_profit);
  // A window without a finished day keeps collecting toward the next one.
  if (days_done_) {
    day_return_sum_ = day_profit_sum_ = 0;
    days_done_ = day_orders_ = day_late_ = 0;
  }
  reward_sum_ = 0;
  reward_n_ = 0;
  day_energy_ = day_km_ = 0;
  return w;
}

std::string HighTrainer::Summary(const TrainingResult& result, bool resumed) {
  return fmt::format(
      "train-high ({}): {} decisions, {} updates in {:.0f} s ({:.0f} decisions/s){}\n"
      "  best on {} val episodes at update {}: profit {:.0f} cents/day -> {}/policy.bin, "
      "model.yaml\n",
      method_.label, result.steps, result.updates, result.seconds, result.samples_per_s,
      resumed ? " (resumed)" : "", val_episodes().size(), result.best_update, result.best_val_score,
      out_dir());
}

}  // namespace

TrainingResult RunTrainHigh(const TrainHighOptions& options) {
  if (options.data_dir.empty()) throw UsageError("train-high needs --data DIR (a city folder)");
  if (options.low_dir.empty()) throw UsageError("train-high needs --low DIR (a train-low folder)");
  if (options.out_dir.empty()) throw UsageError("train-high needs --out DIR");
  RequireCompleteRun(options.low_dir, "--low", options.allow_incomplete);
  const LearnedMethod& method = FindLearnedMethod(options.method);
  WarnIfOtherCity(ReadLowModelCard(options.low_dir).city, options.config.city.name,
                  "--low " + options.low_dir);
  TrainHighOptions resolved = options;
  resolved.config = MethodConfig(method, options.config, options.run.overrides);
  for (const std::string& set : method.overrides) resolved.run.overrides.push_back(set);
  HighTrainer trainer(resolved, method);
  return trainer.Run();
}

}  // namespace tsrl
