// train-high end to end on a tiny world: it beats the Random dispatcher, eval --model picks the
// trained method up by name, and --resume continues.

#include "learn/train_high.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <set>
#include <sstream>

#include "core/eval/eval.h"
#include "core/policy/model_card.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/progress.h"
#include "learn/dispatch_learner.h"
#include "learn/learners.h"
#include "learn/train_low.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

// 3 UAVs, 4 sensing tasks, a 4-hour day (06:00-10:00), 30 synthetic days.
const std::vector<std::string> kTinyWorld = {"uav.count=3",
                                             "sensing.count=4",
                                             "episode.end=10:00",
                                             "data.orders_per_day=60",
                                             "low.hidden=32",
                                             "low.train.num_envs=2",
                                             "high.train.num_envs=2",
                                             "high.train.eval_every=10",
                                             "high.train.checkpoint_every=10",
                                             "high.train.val_days=3",
                                             "high.train.bc_decisions=2000",
                                             "high.train.bc_epochs=8"};

class TinyWorld : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Progress::SetQuiet(true);
    city_ = new testing::TempDir;
    low_ = new testing::TempDir;
    testing::MakeSyntheticCity(city_->path(), 30, "hangzhou", kTinyWorld);
    TrainLowOptions low;
    low.data_dir = city_->path();
    low.out_dir = low_->path();
    low.config = LoadConfigOver(city_->File("config.yaml"), {}, {"low.train.total_steps=4000"});
    low.run.command = "train-low";
    RunTrainLow(low);
  }
  static void TearDownTestSuite() {
    delete low_;
    delete city_;
  }
  TrainHighOptions Options(const std::string& out, int64_t steps,
                           std::vector<std::string> sets = {}) {
    TrainHighOptions o;
    o.data_dir = city_->path();
    o.low_dir = low_->path();
    o.out_dir = out;
    sets.push_back("high.train.total_steps=" + std::to_string(steps));
    o.config = LoadConfigOver(city_->File("config.yaml"), {}, sets);
    o.run.command = "train-high";
    return o;
  }
  // eval of `models` against SFG under the fixture's learned controller, into `out`, with the
  // city's config and `sets`; the caller picks the split, days and seeds.
  EvalOptions SfgEval(const std::string& out, std::vector<std::string> models,
                      const std::vector<std::string>& sets = {}) {
    EvalOptions e;
    e.data_dir = city_->path();
    e.model_dirs = std::move(models);
    e.baselines = {"SFG"};
    e.speeds = {"learned"};
    e.low_dir = low_->path();
    e.out_dir = out;
    e.config = LoadConfigOver(city_->File("config.yaml"), {}, sets);
    e.run.command = "eval";
    return e;
  }
  static testing::TempDir *city_, *low_;
};
testing::TempDir* TinyWorld::city_ = nullptr;
testing::TempDir* TinyWorld::low_ = nullptr;

TEST_F(TinyWorld, AShortTrainingRunBeatsTheRandomDispatcher) {
  testing::TempDir out, eval_dir;
  TrainingResult r = RunTrainHigh(Options(out.path(), 6000));
  EXPECT_GE(r.steps, 6000);
  for (const char* f :
       {"policy.bin", "model.yaml", "curve.csv", "val.csv", "checkpoint.pt", "manifest.yaml"})
    EXPECT_TRUE(FileExists(out.File(f))) << f;
  auto curve = testing::ReadCsvRows(out.File("curve.csv"));
  ASSERT_GE(curve[0].size(), 13u);
  EXPECT_EQ(curve[0][11], "macro_reward");
  EXPECT_EQ(curve[0][12], "profit");
  // The diagnostics: the first update starts from the SFG clone, which mostly decides as SFG
  // does and seldom holds; the first minibatch's ratio is 1; the gradient and critic are live.
  auto column = [&](const std::string& name) {
    const auto it = std::find(curve[0].begin(), curve[0].end(), name);
    EXPECT_NE(it, curve[0].end()) << name;
    return std::stod(curve[1][it - curve[0].begin()]);
  };
  EXPECT_GT(column("sfg_agreement"), 0.6);
  EXPECT_LE(column("sfg_agreement"), 1.0);
  EXPECT_GE(column("null_rate"), 0.0);
  EXPECT_LT(column("null_rate"), 0.4);
  EXPECT_LT(column("ratio_dev0"), 1e-4);
  EXPECT_GT(column("grad_norm"), 0.0);
  EXPECT_GT(column("return_std"), 0.0);
  EXPECT_GT(column("adv_std"), 0.0);
  EXPECT_GT(column("reward_std"), 0.0);
  EXPECT_NEAR(column("lr"), 3e-4, 3e-4);

  // Random with the same learned speed, against the trained model, on the test days.
  EvalOptions e;
  e.data_dir = city_->path();
  e.model_dirs = {out.path()};
  e.baselines = {"Random", "SFG"};
  e.speeds = {};
  e.low_dir = low_->path();
  e.seeds = {0, 1, 2, 3};
  e.out_dir = eval_dir.path();
  e.config = LoadConfigOver(city_->File("config.yaml"), {}, {});
  e.run.command = "eval";
  e.speeds = {"learned"};
  EvalResult result = RunEval(e);
  double random = 0, sfg = 0, tsrl = 0;
  for (const auto& s : result.summary) {
    if (s.method == "Random+learned") random = s.profit_mean;
    if (s.method == "SFG+learned") sfg = s.profit_mean;
    if (s.method == "TSRL") tsrl = s.profit_mean;
  }
  ASSERT_NE(random, 0);
  ASSERT_NE(tsrl, 0);
  // Started from SFG's decisions (high.train.init = sfg), it keeps SFG's edge over Random.
  EXPECT_GT(tsrl, random) << "TSRL " << tsrl << " vs Random " << random;
  EXPECT_GT(tsrl, sfg - 0.02 * sfg) << "TSRL " << tsrl << " vs SFG " << sfg;
  std::printf("tiny world: TSRL %.0f, SFG %.0f, Random %.0f cents/day\n", tsrl, sfg, random);
}

// Every registered learner, trained briefly by the one trainer, beats Random in the tiny world
// (each starts from its clone of SFG; the run checks the whole path: cloning, PPO updates,
// selection, export, eval by name).
class EveryLearnerInATinyWorld : public TinyWorld,
                                 public ::testing::WithParamInterface<std::string> {};

TEST_P(EveryLearnerInATinyWorld, ATrainedModelBeatsRandom) {
  testing::TempDir out, eval_dir;
  TrainHighOptions o = Options(out.path(), 1500);
  o.method = GetParam();
  RunTrainHigh(o);
  const ModelCard card = ReadModelCard(out.path());
  EXPECT_EQ(card.dispatcher, GetParam());
  EvalOptions e;
  e.data_dir = city_->path();
  e.models_dir = "";
  e.model_dirs = {out.path()};
  e.baselines = {"Random"};
  e.speeds = {"learned"};
  e.low_dir = low_->path();
  e.seeds = {0, 1, 2, 3};
  e.out_dir = eval_dir.path();
  e.config = LoadConfigOver(city_->File("config.yaml"), {}, {});
  e.run.command = "eval";
  EvalResult result = RunEval(e);
  double random = 0, learned = 0;
  for (const auto& s : result.summary) {
    if (s.method == "Random+learned") random = s.profit_mean;
    if (s.method == card.method) learned = s.profit_mean;
  }
  ASSERT_NE(random, 0);
  ASSERT_NE(learned, 0) << card.method << " missing from the summary";
  EXPECT_GT(learned, random) << card.method << " " << learned << " vs Random " << random;
  std::printf("tiny world: %s %.0f, Random %.0f cents/day\n", card.method.c_str(), learned, random);
}

// Every registered learner but TSRL, which has its own test above: a new learner is in this
// suite by registering it.
std::vector<std::string> LearnersButTsrl() {
  std::vector<std::string> names;
  for (const auto& [network, factory] : LearnerFactories())
    if (network != "tsrl") names.push_back(network);
  return names;
}

INSTANTIATE_TEST_SUITE_P(Registered, EveryLearnerInATinyWorld,
                         ::testing::ValuesIn(LearnersButTsrl()), [](const auto& info) {
                           std::string n;
                           for (char c : std::string(info.param)) n += std::isalnum(c) ? c : '_';
                           return n;
                         });

// high.train.teacher = rollout: the clone learns the planner's decisions, then DAgger rounds
// of its own states; a second run that asks the same questions (only the reward differs, which
// cloning never reads) takes every label from the memo, and eval tabulates the runs apart.
TEST_F(TinyWorld, ARolloutTeacherIsClonedAndItsLabelsAreSharedThroughTheMemo) {
  testing::TempDir memo, first, second, eval_dir;
  const std::vector<std::string> teacher = {"high.train.teacher=rollout",
                                            "high.train.dagger_rounds=1",
                                            "high.train.dagger_decisions=150",
                                            "high.train.bc_decisions=300",
                                            "rollout.samples=2",
                                            "rollout.candidates=2"};
  TrainHighOptions a = Options(first.path(), 300, teacher);
  a.teacher_memo = memo.path();
  RunTrainHigh(a);
  const std::string log_a = testing::ReadText(first.File("log.txt"));
  EXPECT_THAT(log_a, ::testing::HasSubstr("DAgger round 1 of 1: 450 decisions in all"));
  EXPECT_THAT(log_a, ::testing::HasSubstr("cloned Rollout from 300 decisions and 150 of its own "
                                          "states"));
  EXPECT_THAT(log_a, ::testing::HasSubstr("(0 of 450 labels from " + memo.path() + "/labels-"));
  std::vector<std::string> reward = teacher;
  reward.push_back("reward.lambda_shape=1.0e-4");
  TrainHighOptions b = Options(second.path(), 300, reward);
  b.teacher_memo = memo.path();
  RunTrainHigh(b);
  EXPECT_THAT(testing::ReadText(second.File("log.txt")),
              ::testing::HasSubstr("(450 of 450 labels from " + memo.path() + "/labels-"));
  // Another world (a planner setting) asks other questions: a memo file of its own.
  std::vector<std::string> other = teacher;
  other.push_back("rollout.samples=3");
  testing::TempDir third;
  TrainHighOptions c = Options(third.path(), 300, other);
  c.teacher_memo = memo.path();
  RunTrainHigh(c);
  EXPECT_THAT(testing::ReadText(third.File("log.txt")), ::testing::HasSubstr("(0 of 450 labels"));
  // eval: a Rollout-taught TSRL is a method of its own beside the SFG-taught one.
  testing::TempDir sfg_taught;
  RunTrainHigh(Options(sfg_taught.path(), 300));
  EvalOptions e;
  e.data_dir = city_->path();
  e.low_dir = low_->path();
  e.model_dirs = {first.path(), sfg_taught.path()};
  e.out_dir = eval_dir.path();
  e.config = LoadConfigOver(city_->File("config.yaml"), {}, {});
  e.run.command = "eval";
  e.days = 1;
  std::set<std::string> labels;
  for (const auto& row : RunEval(e).summary) labels.insert(row.method);
  EXPECT_EQ(labels, (std::set<std::string>{"TSRL", "TSRL (rollout teacher)"}));
}

// high.train.advantage = branch: every decision is branched into the sampled action and two
// other draws of the policy, each branch played on to the day's end; the log counts them, the
// run is reproducible, curve.csv measures the gradient's agreement between halves, and a method
// deciding several times per macro step is refused before anything trains.
TEST_F(TinyWorld, BranchAdvantagesPlayEachDecisionAgainstThePolicysOtherDraws) {
  const std::vector<std::string> branch = {"high.train.advantage=branch",
                                           "high.train.branch_draws=2", "high.ppo.measure_snr=true",
                                           "high.train.bc_decisions=300"};
  testing::TempDir first, second;
  RunTrainHigh(Options(first.path(), 200, branch));
  RunTrainHigh(Options(second.path(), 200, branch));
  EXPECT_EQ(testing::ReadText(first.File("policy.bin")),
            testing::ReadText(second.File("policy.bin")));
  const std::string log = testing::ReadText(first.File("log.txt"));
  EXPECT_THAT(log, ::testing::HasSubstr("advantages by branching: each decision against 2 other "
                                        "draws of the policy"));
  int64_t decisions = 0, lines = 0;
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    const size_t at = line.find("branch advantages: ");
    if (at == std::string::npos) continue;
    long long d = 0, compared = 0, played = 0, same = 0;
    ASSERT_EQ(std::sscanf(line.c_str() + at,
                          "branch advantages: %lld decisions, %lld branches compared, %lld "
                          "played, %lld with",
                          &d, &compared, &played, &same),
              4)
        << line;
    EXPECT_EQ(compared, 3 * d) << line;
    // Equal draws are played once: one fork where all three agree, at least two elsewhere.
    EXPECT_LE(played, compared) << line;
    EXPECT_GE(played, same + 2 * (d - same)) << line;
    EXPECT_LE(same, d) << line;
    decisions += d;
    ++lines;
  }
  const auto curve = testing::ReadCsvRows(first.File("curve.csv"));
  EXPECT_EQ(lines, static_cast<int64_t>(curve.size()) - 1);  // one line per update
  EXPECT_GE(decisions, 200);
  const auto& header = curve[0];
  const size_t cosine = std::find(header.begin(), header.end(), "grad_cosine") - header.begin();
  ASSERT_LT(cosine, header.size());
  for (size_t r = 1; r < curve.size(); ++r) {
    const double c = std::stod(curve[r][cosine]);
    EXPECT_TRUE(c >= -1 && c <= 1) << "row " << r << ": " << c;
  }
  testing::TempDir refused;
  TrainHighOptions d2sn = Options(refused.path(), 200, branch);
  d2sn.method = "d2sn";
  try {
    RunTrainHigh(d2sn);
    ADD_FAILURE() << "D2SN trained with branch advantages";
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("high.train.advantage = branch"));
  }
}

// The anchored warm start: the critic's warm-up updates leave the policy exactly the clone (KL
// to it 0, the same greedy decisions), the learning rate then ramps up, the anchor survives
// --resume, and the branches compare the sampled action with holding and SFG's choice.
TEST_F(TinyWorld, AnAnchoredWarmStartFitsTheCriticFirstAndKeepsItsAnchorOverAResume) {
  const std::vector<std::string> anchored = {
      "high.train.kl_to_clone=0.5",   "high.ppo.critic_warmup_updates=2",
      "high.ppo.lr_warmup_updates=2", "high.ppo.target_kl=0.02",
      "high.train.advantage=branch",  "high.train.branch_baseline=hold-and-sfg",
      "high.train.bc_decisions=300",  "high.ppo.rollout=100",
      "high.train.eval_every=1",      "high.train.checkpoint_every=1",
      "high.ppo.anneal_lr=false"};
  testing::TempDir straight, split;
  TrainHighOptions whole = Options(straight.path(), 500, anchored);
  RunTrainHigh(whole);
  const std::string log = testing::ReadText(straight.File("log.txt"));
  EXPECT_THAT(log, ::testing::HasSubstr("each decision against holding and SFG's choice"));
  EXPECT_THAT(log, ::testing::HasSubstr("pulled towards the clone: 0.5 x KL(policy || clone)"));
  const auto curve = testing::ReadCsvRows(straight.File("curve.csv"));
  ASSERT_GE(curve.size(), 5u);
  auto column = [&](const std::string& name) {
    const auto& h = curve[0];
    const size_t c = std::find(h.begin(), h.end(), name) - h.begin();
    EXPECT_LT(c, h.size()) << name;
    return c;
  };
  const size_t critic = column("critic_only"), kl = column("kl_anchor"), lr = column("lr"),
               epochs = column("epochs");
  const double base_lr = whole.config.high.ppo.lr;
  for (size_t r = 1; r <= 3; ++r) EXPECT_EQ(std::stod(curve[r][kl]), 0.0) << "row " << r;
  EXPECT_EQ(curve[1][critic], "1");
  EXPECT_EQ(curve[2][critic], "1");
  EXPECT_EQ(curve[3][critic], "0");
  EXPECT_NEAR(std::stod(curve[3][lr]), base_lr / 2, 1e-9);
  EXPECT_NEAR(std::stod(curve[4][lr]), base_lr, 1e-9);
  // The acting copy's log-probabilities of the drawn decisions are libtorch's, update by update.
  const size_t logp_dev = column("logp_dev");
  for (size_t r = 1; r < curve.size(); ++r) {
    const int e = std::stoi(curve[r][epochs]);
    EXPECT_TRUE(e >= 1 && e <= whole.config.high.ppo.epochs) << "row " << r;
    ASSERT_FALSE(curve[r][logp_dev].empty()) << "row " << r;
    EXPECT_LT(std::stod(curve[r][logp_dev]), 1e-4) << "row " << r;
  }
  // The validations of the warm-up updates score the clone itself: Δ 0 against the start, and
  // the same Δ against SFG as the start's.
  const auto val = testing::ReadCsvRows(straight.File("val.csv"));
  ASSERT_GE(val.size(), 4u);
  const auto& vh = val[0];
  const size_t vs_start = std::find(vh.begin(), vh.end(), "delta_vs_start") - vh.begin(),
               vs_sfg = std::find(vh.begin(), vh.end(), "delta_vs_sfg") - vh.begin();
  ASSERT_LT(vs_start, vh.size());
  ASSERT_LT(vs_sfg, vh.size());
  EXPECT_EQ(vh.back(), "best");
  for (size_t r = 1; r <= 3; ++r) {
    EXPECT_EQ(val[r][2], val[1][2]) << "row " << r;
    EXPECT_EQ(std::stod(val[r][vs_start]), 0.0) << "row " << r;
    EXPECT_EQ(val[r][vs_sfg], val[1][vs_sfg]) << "row " << r;
  }
  // delta_vs_sfg is against SFG itself: the start's J over (1 + Δ) is SFG's mean J on the same
  // validation episodes as eval plays them (the first 3 val days, seeds 0-2).
  testing::TempDir eval_dir;
  EvalOptions e = SfgEval(eval_dir.path(), {});
  e.split = DaySplit::kVal;
  e.days = 3;
  e.seeds = {0, 1, 2};
  double sfg = 0;
  for (const auto& s : RunEval(e).summary)
    if (s.method == "SFG+learned") sfg = s.profit_mean;
  ASSERT_NE(sfg, 0);
  EXPECT_NEAR(std::stod(val[1][2]) / (1 + std::stod(val[1][vs_sfg])), sfg, 1.0);

  // Stopped after 300 decisions and resumed: the anchor comes back from the checkpoint.
  RunTrainHigh(Options(split.path(), 300, anchored));
  TrainHighOptions resume = Options(split.path(), 500, anchored);
  resume.resume = true;
  RunTrainHigh(resume);
  const auto resumed = testing::ReadCsvRows(split.File("curve.csv"));
  ASSERT_EQ(resumed.size(), curve.size());
  const size_t last = curve.size() - 1;
  EXPECT_EQ(resumed[last][kl], curve[last][kl]);
  EXPECT_TRUE(testing::ReadText(split.File("last_policy.bin")) ==
              testing::ReadText(straight.File("last_policy.bin")));

  testing::TempDir refused;
  std::vector<std::string> random_start = anchored;
  random_start.push_back("high.train.init=random");
  try {
    RunTrainHigh(Options(refused.path(), 300, random_start));
    ADD_FAILURE() << "an anchor without a clone was accepted";
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("high.train.kl_to_clone"));
  }
}

// The learnability test (issue 36): a world where SFG is provably not optimal. Sensing earns
// nothing (objective.w_z = 0) and costs energy (w_e = 3e-4 cents per joule), so every task SFG
// takes lowers J and holding is right; a task's window (0.8-1 h) outlasts a macro step, so holding
// once only delays it. The clone never holds. Branch advantages against holding and SFG's choice
// teach the policy to hold within a short run: it keeps an update and beats SFG significantly on
// the test days. Measured on this machine (not asserted: another CPU's floating point takes
// another path): GAE, today's default, keeps no update in the same run; branching against the
// policy's own draws learns it too, more slowly; at lr 3e-4 branching needs
// ppo.center_advantages = false, since every sampled decision is worse than holding by about the
// same amount and centring removes that.
TEST_F(TinyWorld, LearnsToHoldWhereSensingOnlyCostsWhichSfgNeverDoes) {
  const std::vector<std::string> world = {"objective.w_z=0", "objective.w_e=3e-4",
                                          "sensing.window_min_h=0.8", "sensing.window_max_h=1.0"};
  std::vector<std::string> training = world;
  for (const char* s :
       {"high.train.bc_decisions=2000", "high.train.bc_epochs=8", "high.train.eval_every=2",
        "high.train.val_days=3", "high.ppo.rollout=128", "high.ppo.lr=1e-3"})
    training.push_back(s);
  auto null_rates = [](const std::string& dir) {
    const auto curve = testing::ReadCsvRows(dir + "/curve.csv");
    const size_t c = std::find(curve[0].begin(), curve[0].end(), "null_rate") - curve[0].begin();
    std::vector<double> rates;
    for (size_t r = 1; r < curve.size(); ++r) rates.push_back(std::stod(curve[r].at(c)));
    return rates;
  };

  testing::TempDir taught;
  std::vector<std::string> branch = training;
  for (const char* s : {"high.train.advantage=branch", "high.train.branch_baseline=hold-and-sfg",
                        "high.ppo.center_advantages=false", "high.train.confirm_seeds=2"})
    branch.push_back(s);
  const TrainingResult result = RunTrainHigh(Options(taught.path(), 3000, branch));
  EXPECT_GT(result.best_update, 0) << "no update kept";
  EXPECT_GT(null_rates(taught.path()).back(), 0.5);

  // The confirmation: the kept policy against SFG on the 3 val days with seeds 3 and 4, which
  // selection (seeds 0-2) never played, is what eval finds on those episodes.
  EXPECT_EQ(ManifestValue(taught.path(), "", "confirm_episodes"), "6");
  double confirmed = 0, low = 0, high = 0;
  ASSERT_EQ(std::sscanf(ManifestValue(taught.path(), "", "confirm_delta_vs_sfg").c_str(),
                        "%lf [%lf, %lf]", &confirmed, &low, &high),
            3);
  double vs_start = 0;
  ASSERT_EQ(std::sscanf(ManifestValue(taught.path(), "", "confirm_delta_vs_start").c_str(), "%lf",
                        &vs_start),
            1);
  EXPECT_GT(vs_start, 0);
  testing::TempDir confirm_dir;
  EvalOptions c = SfgEval(confirm_dir.path(), {taught.path()}, world);
  c.split = DaySplit::kVal;
  c.days = 3;
  c.seeds = {3, 4};
  for (const auto& s : RunEval(c).summary)
    if (s.method == "TSRL") {
      EXPECT_NEAR(s.delta_vs_best_baseline, confirmed, 2e-6);
      EXPECT_NEAR(s.delta_ci_low, low, 2e-6);
    }

  testing::TempDir eval_dir;
  EvalOptions e = SfgEval(eval_dir.path(), {taught.path()}, world);
  e.seeds = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  bool found = false;
  for (const auto& s : RunEval(e).summary) {
    if (s.method != "TSRL") continue;
    found = true;
    ASSERT_TRUE(s.has_delta);
    EXPECT_GT(s.delta_ci_low, 0) << "TSRL vs SFG: " << s.delta_vs_best_baseline << " ["
                                 << s.delta_ci_low << ", " << s.delta_ci_high << "]";
  }
  EXPECT_TRUE(found);
}

TEST_F(TinyWorld, ResumeContinuesAndAnExistingCheckpointIsNotOverwritten) {
  testing::TempDir out;
  TrainingResult first = RunTrainHigh(Options(out.path(), 600));
  EXPECT_THROW(RunTrainHigh(Options(out.path(), 1200)), UsageError);
  TrainHighOptions resume = Options(out.path(), 1200);
  resume.resume = true;
  TrainingResult second = RunTrainHigh(resume);
  EXPECT_GE(second.steps, 1200);
  EXPECT_GT(second.updates, first.updates);
  EXPECT_EQ(static_cast<int>(testing::ReadCsvRows(out.File("curve.csv")).size()) - 1,
            second.updates);
  EXPECT_THAT(testing::ReadText(out.File("model.yaml")), ::testing::HasSubstr("method: \"TSRL\""));
}

TEST_F(TinyWorld, VariantsNameTheirMethods) {
  testing::TempDir sd, sr;
  TrainHighOptions a = Options(sd.path(), 300);
  a.method = "wo-sd";
  RunTrainHigh(a);
  EXPECT_THAT(testing::ReadText(sd.File("model.yaml")), ::testing::HasSubstr("method: \"w/o SD\""));
  EXPECT_THAT(testing::ReadText(sd.File("model.yaml")), ::testing::HasSubstr("dispatcher: wo-sd"));
  TrainHighOptions b = Options(sr.path(), 300);
  b.method = "wo-sr";
  RunTrainHigh(b);
  EXPECT_THAT(testing::ReadText(sr.File("model.yaml")), ::testing::HasSubstr("method: \"w/o SR\""));
  TrainHighOptions bad = Options(sr.path(), 300);
  bad.method = "nope";
  EXPECT_THROW(RunTrainHigh(bad), UsageError);
}

// w/o SR is one descriptor: every spelling trains TSRL's network without the shaping reward,
// recorded as such in config.yaml and model.yaml.
TEST_F(TinyWorld, EverySpellingOfWithoutShapingTrainsWithoutIt) {
  for (const std::string spelling : {"wo-sr", "WO-SR", "w/o SR"}) {
    SCOPED_TRACE(spelling);
    testing::TempDir out;
    TrainHighOptions o = Options(out.path(), 200, {"high.train.init=random"});
    o.method = spelling;
    RunTrainHigh(o);
    const ModelCard card = ReadModelCard(out.path());
    EXPECT_EQ(card.method, "w/o SR");
    EXPECT_EQ(card.variant, "wo-sr");
    EXPECT_EQ(card.dispatcher, "tsrl");
    const Config trained = LoadConfigOver(out.File("config.yaml"), {}, {});
    EXPECT_EQ(trained.reward.lambda_shape, 0.0);
  }
  // A --set that contradicts the method is refused, not silently overridden.
  testing::TempDir out;
  TrainHighOptions o = Options(out.path(), 200);
  o.method = "wo-sr";
  o.run.overrides = {"reward.lambda_shape=0.001"};
  o.config.reward.lambda_shape = 0.001;
  EXPECT_THROW(RunTrainHigh(o), UsageError);
}

}  // namespace
}  // namespace tsrl
