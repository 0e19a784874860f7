// The batched environment of the Python module: a day played through it with a dispatcher's
// decisions is EpisodeRunner's day, refused actions change nothing, and thread counts do not
// change results.

#include "core/gym/vector_env.h"

#include <gtest/gtest.h>

#include "core/policy/dispatch_step.h"
#include "core/policy/heuristics.h"
#include "core/util/civil_time.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

class VectorEnvTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    testing::MakeSyntheticCity(dir_->path(), 5, "hangzhou", {"uav.count=6", "sensing.count=30"});
  }
  static void TearDownTestSuite() { delete dir_; }

  void SetUp() override {
    config_ = LoadConfigOver(dir_->File("config.yaml"), {}, {});
    source_ =
        std::make_shared<ScenarioSource>(ScenarioSource::FromCityFolder(config_, dir_->path()));
    days_ = source_->Days(DaySplit::kTrain);
    ASSERT_FALSE(days_.empty());
  }

  // What the environments write, sized for `env`.
  struct Buffers {
    explicit Buffers(const VectorDispatchEnv& env) {
      const size_t n = env.num_envs(), u = env.num_uavs(), t = env.num_tasks();
      uav_mask.resize(n * u);
      pair_mask.resize(n * u * (t + 1));
      reward.resize(n);
      terminated.resize(n);
      profit.resize(n);
      out.uav_mask = uav_mask.data();
      out.pair_mask = pair_mask.data();
      out.reward = reward.data();
      out.terminated = terminated.data();
      out.profit = profit.data();
    }
    std::vector<uint8_t> uav_mask, pair_mask, terminated;
    std::vector<double> reward, profit;
    VectorEnvBuffers out;
  };

  // SFG's decision for every environment.
  static std::vector<std::vector<MacroAction>> Sfg(const VectorDispatchEnv& env,
                                                   SensingFirstGreedy& sfg) {
    std::vector<std::vector<MacroAction>> actions(env.num_envs());
    for (int e = 0; e < env.num_envs(); ++e) actions[e] = {sfg.Decide(env.observation(e))};
    return actions;
  }

  VectorEnvOptions Options(int num_envs, std::vector<EpisodeKey> episodes = {}) {
    VectorEnvOptions o;
    o.num_envs = num_envs;
    o.episodes = std::move(episodes);
    return o;
  }

  static testing::TempDir* dir_;
  Config config_;
  std::shared_ptr<ScenarioSource> source_;
  std::vector<Date> days_;
};
testing::TempDir* VectorEnvTest::dir_ = nullptr;

TEST_F(VectorEnvTest, ADayPlayedWithSfgHasEpisodeRunnersProfitAndTheRewardsSumToIt) {
  const EpisodeKey key{days_[0], 4};
  VectorDispatchEnv env(source_, config_, Options(1, {key}));
  Buffers b(env);
  env.Reset(std::nullopt, b.out);
  const double start_profit = b.profit[0];
  SensingFirstGreedy sfg;
  double rewards = 0;
  int steps = 0;
  while (true) {
    env.Step(Sfg(env, sfg), b.out);
    rewards += b.reward[0];
    ++steps;
    if (b.terminated[0]) break;
    ASSERT_LT(steps, 10000);
  }
  ASSERT_EQ(env.finished().size(), 1u);
  const FinishedEpisode& done = env.finished()[0];
  EXPECT_EQ(done.key.date, key.date);
  EXPECT_EQ(done.key.seed, 4u);

  SensingEnv reference_env(config_);
  SensingFirstGreedy reference_sfg;
  MaxSpeedController max;
  EpisodeRunner runner(&reference_env, &reference_sfg, &max);
  const EpisodeMetrics expected = runner.Run(source_->Make(key.date, key.seed)).metrics;
  EXPECT_EQ(done.metrics.profit, expected.profit);  // exactly: the same operations in order
  EXPECT_EQ(done.metrics.orders_done, expected.orders_done);
  EXPECT_EQ(done.metrics.sensing_done, expected.sensing_done);
  EXPECT_NEAR(start_profit + rewards, expected.profit, 1e-6 * std::abs(expected.profit));
  // Auto-reset: the environment is on its next episode (the fixed list again) at its start.
  EXPECT_EQ(b.profit[0], start_profit);
}

TEST_F(VectorEnvTest, ARefusedActionChangesNoEnvironment) {
  VectorDispatchEnv env(source_, config_, Options(2));
  Buffers b(env);
  env.Reset(7, b.out);
  const std::vector<uint8_t> masks_before = b.pair_mask;
  SensingFirstGreedy sfg;
  auto good = Sfg(env, sfg);
  ASSERT_NE(good[0][0].task, MacroAction::kNoTask);

  auto bad = good;
  bad[1] = {{0, 9999}};  // out of range
  try {
    env.Step(bad, b.out);
    FAIL() << "an out-of-range task was accepted";
  } catch (const InvalidAction& e) {
    EXPECT_NE(std::string(e.what()).find("env 1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(0, 9999)"), std::string::npos) << e.what();
  }
  // The same task twice in one list: the second is refused after the first was applied, and
  // undone; env 0's valid list is undone too.
  auto twice = good;
  twice[0] = {good[0][0], {good[0][0].uav, good[0][0].task}};
  EXPECT_THROW(env.Step(twice, b.out), InvalidAction);
  twice = good;
  twice[0] = {good[0][0], good[1][0]};
  twice[1] = {{-5, 0}};
  EXPECT_THROW(env.Step(twice, b.out), InvalidAction);
  EXPECT_THROW(env.Step({good[0]}, b.out), InvalidAction);  // one action for two envs

  // After the refusals the environments are where they were: the same decisions give what a
  // fresh copy gives.
  EXPECT_EQ(b.pair_mask, masks_before);
  VectorDispatchEnv fresh(source_, config_, Options(2));
  Buffers fb(fresh);
  fresh.Reset(7, fb.out);
  for (int k = 0; k < 30; ++k) {
    env.Step(Sfg(env, sfg), b.out);
    fresh.Step(Sfg(fresh, sfg), fb.out);
    ASSERT_EQ(b.reward, fb.reward) << "step " << k;
    ASSERT_EQ(b.pair_mask, fb.pair_mask) << "step " << k;
  }
}

// SFG asked twice per macro step (D2SN's way of deciding), recording its decisions.
class SfgTwice : public Dispatcher {
 public:
  MacroAction Decide(const DispatchObservation& obs) override {
    if (obs.decision == 0) groups.emplace_back();
    MacroAction a = sfg_.Decide(obs);
    groups.back().push_back(a);
    return a;
  }
  bool WantsAnother() const override { return groups.back().size() < 2; }
  std::vector<std::vector<MacroAction>> groups;

 private:
  SensingFirstGreedy sfg_;
};

TEST_F(VectorEnvTest, SeveralDecisionsPerStepAreAppliedInOrderAsPlayDispatchStepDoes) {
  const EpisodeKey key{days_[1], 6};
  SensingEnv reference_env(config_);
  SfgTwice twice;
  MaxSpeedController max;
  EpisodeRunner runner(&reference_env, &twice, &max);
  const EpisodeMetrics expected = runner.Run(source_->Make(key.date, key.seed)).metrics;
  size_t pairs = 0;
  for (const auto& g : twice.groups) pairs += g.size();
  ASSERT_GT(pairs, twice.groups.size()) << "no macro step had two decisions";

  VectorDispatchEnv env(source_, config_, Options(1, {key}));
  Buffers b(env);
  env.Reset(std::nullopt, b.out);
  for (size_t k = 0; k < twice.groups.size(); ++k) {
    ASSERT_EQ(b.terminated[0], 0) << "the day ended after " << k << " decision points";
    env.Step({twice.groups[k]}, b.out);
  }
  ASSERT_EQ(b.terminated[0], 1);
  ASSERT_EQ(env.finished().size(), 1u);
  EXPECT_EQ(env.finished()[0].metrics.profit, expected.profit);
}

TEST_F(VectorEnvTest, AnEmptyListIsTheNullDecision) {
  VectorDispatchEnv none(source_, config_, Options(1, {{days_[0], 1}}));
  VectorDispatchEnv null(source_, config_, Options(1, {{days_[0], 1}}));
  Buffers a(none), b(null);
  none.Reset(std::nullopt, a.out);
  null.Reset(std::nullopt, b.out);
  for (int k = 0; k < 40; ++k) {
    const DispatchObservation& obs = null.observation(0);
    int valid = 0;
    while (!obs.uav_mask[valid]) ++valid;
    none.Step({{}}, a.out);
    null.Step({{{valid, MacroAction::kNoTask}}}, b.out);
    ASSERT_EQ(a.reward, b.reward) << k;
    ASSERT_EQ(a.pair_mask, b.pair_mask) << k;
  }
}

// reward_shape is train-high's shaping term: measured from the state after the decisions
// (train_high.cpp begins its meter after PlayDispatchStep).
TEST_F(VectorEnvTest, TheShapingTermIsMeasuredFromTheDecisionsAsTrainHighDoes) {
  Config config = config_;
  config.reward.lambda_shape = 0.01;
  const EpisodeKey key{days_[0], 3};
  DayScenario day = source_->Make(key.date, key.seed);
  SensingEnv reference(config);
  SensingFirstGreedy sfg;
  MaxSpeedController max;
  MacroRewardMeter meter(config, config.reward.lambda_shape);
  DispatchObservation obs;
  SpeedObservation speed_obs;
  speed_obs.Reserve(reference.num_uavs());
  std::vector<double> fractions(reference.num_uavs()), airspeeds(reference.num_uavs());
  std::vector<double> expected;
  reference.Reset(day);
  bool measuring = false;
  while (!reference.done()) {
    if (reference.at_macro_step()) {
      reference.BuildDispatchObservation(&obs);
      if (obs.any_valid) {
        if (measuring) expected.push_back(meter.End(reference).shape);
        PlayDispatchStep(reference, sfg, &obs);
        meter.Begin(reference);
        measuring = true;
      }
    }
    reference.BuildSpeedObservation(&speed_obs);
    max.Act(speed_obs, std::span<double>(fractions.data(), speed_obs.rows));
    std::fill(airspeeds.begin(), airspeeds.end(), 0.0);
    for (int r = 0; r < speed_obs.rows; ++r)
      airspeeds[speed_obs.uav[r]] = fractions[r] * reference.max_airspeed_mpm();
    reference.MicroStep(airspeeds);
  }
  expected.push_back(meter.End(reference).shape);

  VectorDispatchEnv env(source_, config, Options(1, {key}));
  Buffers b(env);
  std::vector<double> shape(1);
  b.out.reward_shape = shape.data();
  env.Reset(std::nullopt, b.out);
  std::vector<double> got;
  SensingFirstGreedy policy;
  do {
    env.Step(Sfg(env, policy), b.out);
    got.push_back(shape[0]);
  } while (!b.terminated[0]);
  ASSERT_EQ(got.size(), expected.size());
  for (size_t k = 0; k < got.size(); ++k) EXPECT_DOUBLE_EQ(got[k], expected[k]) << k;
  EXPECT_TRUE(std::any_of(got.begin(), got.end(), [](double v) { return v != 0; }));
}

TEST_F(VectorEnvTest, StepBeforeResetIsRefused) {
  VectorDispatchEnv env(source_, config_, Options(1));
  Buffers b(env);
  EXPECT_THROW(env.Step({{}}, b.out), UsageError);
}

TEST_F(VectorEnvTest, ResetWithoutASeedGoesOnDrawingAndEachEnvKeepsItsOwnList) {
  VectorDispatchEnv env(source_, config_, Options(2));
  std::vector<int64_t> seed(2);
  VectorEnvBuffers out;
  out.episode_seed = seed.data();
  env.Reset(std::nullopt, out);
  const auto first = seed;
  env.Reset(std::nullopt, out);
  EXPECT_NE(seed, first);
  env.Reset(0, out);  // the constructor's seed again
  EXPECT_EQ(seed, first);

  // Five fixed episodes on two environments: env 0 plays 0, 2, 4, 0, ...; env 1 plays 1, 3, 1.
  std::vector<EpisodeKey> keys;
  for (uint64_t s = 0; s < 5; ++s) keys.push_back({days_[0], s});
  VectorDispatchEnv fixed(source_, config_, Options(2, keys));
  fixed.Reset(std::nullopt, out);
  std::vector<std::vector<int64_t>> played(2);
  for (int r = 0; r < 4; ++r) {
    for (int e = 0; e < 2; ++e) played[e].push_back(seed[e]);
    fixed.Reset(std::nullopt, out);
  }
  EXPECT_EQ(played[0], (std::vector<int64_t>{0, 2, 4, 0}));
  EXPECT_EQ(played[1], (std::vector<int64_t>{1, 3, 1, 3}));
}

TEST_F(VectorEnvTest, ThreadCountsGiveIdenticalResults) {
  auto play = [&](int threads) {
    VectorEnvOptions o = Options(5);
    o.threads = threads;
    VectorDispatchEnv env(source_, config_, o);
    Buffers b(env);
    env.Reset(11, b.out);
    SensingFirstGreedy sfg;
    std::vector<double> trace;
    for (int k = 0; k < 200; ++k) {
      env.Step(Sfg(env, sfg), b.out);
      trace.insert(trace.end(), b.reward.begin(), b.reward.end());
      for (const auto& f : env.finished()) trace.push_back(f.metrics.profit);
    }
    return trace;
  };
  EXPECT_EQ(play(1), play(3));
}

TEST_F(VectorEnvTest, DrawnEpisodesFollowTheSeedAndStayInTheSplit) {
  VectorDispatchEnv env(source_, config_, Options(4));
  std::vector<int32_t> day(4);
  std::vector<int64_t> seed(4);
  VectorEnvBuffers out;
  out.day = day.data();
  out.episode_seed = seed.data();
  env.Reset(5, out);
  auto day_a = day;
  auto seed_a = seed;
  env.Reset(6, out);
  EXPECT_NE(seed, seed_a);
  env.Reset(5, out);
  EXPECT_EQ(day, day_a);
  EXPECT_EQ(seed, seed_a);
  for (int32_t d : day) EXPECT_NE(std::find(days_.begin(), days_.end(), Date{d}), days_.end()) << d;
}

TEST_F(VectorEnvTest, BadOptionsAreUsageErrors) {
  VectorEnvOptions o = Options(1);
  o.speed = "warp";
  EXPECT_THROW(VectorDispatchEnv(source_, config_, o), UsageError);
  o = Options(0);
  EXPECT_THROW(VectorDispatchEnv(source_, config_, o), UsageError);
  o = Options(1, {{*ParseIsoDate("1999-01-01"), 0}});
  try {
    VectorDispatchEnv env(source_, config_, o);
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("1999-01-01"), std::string::npos);
  }
}

}  // namespace
}  // namespace tsrl
