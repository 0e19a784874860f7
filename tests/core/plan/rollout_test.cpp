// The Rollout planner and the forks under it (docs/methods.md §17): a fork plays on exactly as
// the live episode does, rollout never does worse than its base when it knows the future, a
// fair rollout never reads the future, and the answer does not depend on the thread count.

#include "core/policy/rollout.h"

#include <gtest/gtest.h>

#include <tuple>

#include "core/eval/episode.h"
#include "core/plan/future.h"
#include "core/policy/heuristics.h"
#include "core/policy/registry.h"
#include "core/util/worker_pool.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

// The decisions applied (assignments) and the orders delivered, by time.
class DecisionLog : public EventSink {
 public:
  void OnEvent(const SimEvent& e) override {
    if (e.type == EventType::kSensingAssigned) assigned.emplace_back(e.t_min, e.uav, e.task);
  }
  std::vector<std::tuple<double, int, int>> assigned;
  std::vector<std::tuple<double, int, int>> Before(double t) const {
    std::vector<std::tuple<double, int, int>> out;
    for (const auto& a : assigned)
      if (std::get<0>(a) <= t) out.push_back(a);
    return out;
  }
};

class RolloutTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    testing::MakeSyntheticCity(dir_->path(), 12, "hangzhou", {"data.split=[8,2,2]"});
    source_ = new ScenarioSource(ScenarioSource::FromCityFolder(
        LoadConfigOver(dir_->File("config.yaml"), {}, {}), dir_->path()));
  }
  static void TearDownTestSuite() {
    delete source_;
    delete dir_;
  }

  // A small, busy world: few UAVs for many tasks, so that dispatching matters.
  static Config SmallWorld(std::vector<std::string> sets = {}) {
    sets.insert(sets.begin(), {"uav.count=5", "rollout.samples=2", "rollout.candidates=3"});
    return ApplySets(source_->config(), sets);
  }

  struct Outcome {
    EpisodeMetrics metrics;
    DecisionLog log;
  };

  static Outcome Play(const std::string& method, const Config& config, const DayScenario& day,
                      int threads = 1) {
    ComponentContext context;
    context.config = &config;
    auto dispatcher = MakeDispatcher(FindMethod(method).dispatcher, context);
    auto speed = MakeSpeedController("max", context);
    SensingEnv env(config);
    EpisodeRunner runner(&env, dispatcher.get(), speed.get());
    WorkerPool pool(threads);
    runner.EnablePlanning({source_, [&] { return MakeSpeedController("max", context); }, &pool});
    Outcome out;
    out.metrics = runner.Run(day, &out.log).metrics;
    return out;
  }

  // A day whose morning wind lets the UAVs fly (some synthetic days blow harder than v_max).
  static DayScenario CalmDay(uint64_t seed) {
    for (const CityDay& d : source_->city().days) {
      DayScenario day = source_->Make(d.date, seed);
      if (day.wind_mpm[0].Norm() < 200 && day.wind_mpm[60].Norm() < 200) return day;
    }
    ADD_FAILURE() << "no calm day in the test city";
    return source_->Make(source_->city().days[0].date, seed);
  }

  static testing::TempDir* dir_;
  static ScenarioSource* source_;
};
testing::TempDir* RolloutTest::dir_ = nullptr;
ScenarioSource* RolloutTest::source_ = nullptr;

TEST_F(RolloutTest, AForkPlaysOnExactlyAsTheLiveEpisodeAndWritesNoEvents) {
  Config config = SmallWorld();
  DayScenario day = CalmDay(1);
  SensingEnv live(config), fork(config);
  SensingFirstGreedy sfg;
  MaxSpeedController speed;
  DispatchObservation obs;
  SpeedObservation speed_obs;
  std::vector<double> fractions(config.uav.count), airspeeds(config.uav.count);
  DecisionLog live_events;
  live.set_event_sink(&live_events);
  live.set_planning_airspeed(live.max_airspeed_mpm());
  live.Reset(day);
  auto play_to = [&](SensingEnv& env, int until) {
    while (!env.done() && env.step() < until) {
      if (env.at_macro_step()) PlayDispatchStep(env, sfg, &obs);
      FlyMicroStep(env, speed, &speed_obs, &fractions, &airspeeds);
    }
  };
  play_to(live, 60);  // 11:00, with orders in flight and tasks assigned
  ASSERT_GT(live.metrics().orders_done, 0);
  ASSERT_GT(live_events.assigned.size(), 0u);
  const size_t events_before = live_events.assigned.size();
  fork.CopyStateFrom(live, day);  // the episode's own future: the same episode
  EXPECT_EQ(fork.profit(), live.profit());
  EXPECT_EQ(fork.StateDigest(), live.StateDigest());
  play_to(fork, fork.step() + 1);
  EXPECT_NE(fork.StateDigest(), live.StateDigest());  // a micro step later
  play_to(fork, fork.num_steps());
  EXPECT_EQ(live_events.assigned.size(), events_before) << "the fork wrote into the live sink";
  play_to(live, live.num_steps());
  EXPECT_EQ(fork.profit(), live.profit());
  EXPECT_EQ(fork.metrics().orders_done, live.metrics().orders_done);
  EXPECT_EQ(fork.metrics().energy_j, live.metrics().energy_j);
  EXPECT_EQ(fork.metrics().sensing_done, live.metrics().sensing_done);
}

TEST_F(RolloutTest, AForkOfAShorterKnownDayReleasesOnlyItsOwnOrders) {
  Config config = SmallWorld();
  DayScenario day = CalmDay(1);
  SensingEnv live(config), fork(config);
  live.set_planning_airspeed(live.max_airspeed_mpm());
  live.Reset(day);
  std::vector<double> airspeeds(config.uav.count, live.max_airspeed_mpm());
  while (live.step() < 40) live.MicroStep(airspeeds);
  DayScenario known;
  live.KnownSoFar(&known);
  EXPECT_EQ(static_cast<int>(known.orders.size()), live.released_orders());
  EXPECT_LT(known.orders.size(), day.orders.size());
  EXPECT_EQ(known.wind_mpm.size(), 41u);  // up to the current micro step's
  for (const SimOrder& o : known.orders) EXPECT_LE(o.release_min, live.now());
  // Known orders only, wind held: the fork plays on without a new order.
  known.wind_mpm.resize(live.num_steps(), known.wind_mpm.back());
  fork.CopyStateFrom(live, known);
  while (!fork.done()) fork.MicroStep(airspeeds);
  EXPECT_EQ(fork.metrics().orders_total, live.released_orders());
  EXPECT_LE(fork.metrics().orders_done, live.released_orders());
  EXPECT_GT(fork.metrics().orders_done, live.metrics().orders_done);  // it did fly on
}

// Rollout's guarantee (Bertsekas' cost improvement): knowing the future, to the day's end, with
// the base's own choice among the candidates, it never earns less than the base. Exact, since
// the simulator is deterministic.
TEST_F(RolloutTest, ClairvoyantRolloutNeverEarnsLessThanItsBase) {
  Config config = SmallWorld();
  int better = 0;
  for (Date date : source_->Days(DaySplit::kTest))
    for (uint64_t seed : {0, 1, 2}) {
      DayScenario day = source_->Make(date, seed);
      const double sfg = Play("SFG", config, day).metrics.profit;
      const double rollout = Play("Rollout-clairvoyant", config, day).metrics.profit;
      EXPECT_GE(rollout, sfg) << FormatIsoDate(date) << " seed " << seed;
      better += rollout > sfg;
    }
  EXPECT_GT(better, 0) << "the planner never found anything: the test would pass vacuously";
}

// A fair rollout reads the episode only through KnownSoFar: changing what comes after T (the
// orders released after T, the wind after T's micro step) leaves every decision up to T as it
// was. The clairvoyant one does see the change, which shows the test can tell.
TEST_F(RolloutTest, AFairRolloutDecidesTheSameWhateverTheFutureHolds) {
  Config config = SmallWorld();
  const double cut = config.episode.start_min + 5 * config.sim.micro_step_min * config.sim.K * 6;
  int clairvoyant_saw_it = 0;
  for (Date date : source_->Days(DaySplit::kTest)) {
    DayScenario day = source_->Make(date, 0);
    DayScenario changed = day;
    // After T: another day's orders and a gale from the east.
    const DayScenario other = source_->Make(source_->Days(DaySplit::kVal)[0], 0);
    std::erase_if(changed.orders, [&](const SimOrder& o) { return o.release_min > cut; });
    for (const SimOrder& o : other.orders)
      if (o.release_min > cut) changed.orders.push_back(o);
    const int cut_step =
        static_cast<int>((cut - config.episode.start_min) / config.sim.micro_step_min);
    for (size_t s = cut_step + 1; s < changed.wind_mpm.size(); ++s) changed.wind_mpm[s] = {-600, 0};
    ASSERT_NE(day.orders.size(), changed.orders.size());
    const auto fair = Play("Rollout", config, day).log.Before(cut);
    ASSERT_FALSE(fair.empty());
    EXPECT_EQ(Play("Rollout", config, changed).log.Before(cut), fair) << FormatIsoDate(date);
    clairvoyant_saw_it += Play("Rollout-clairvoyant", config, day).log.Before(cut) !=
                          Play("Rollout-clairvoyant", config, changed).log.Before(cut);
  }
  EXPECT_GT(clairvoyant_saw_it, 0);
}

TEST_F(RolloutTest, ForksGiveTheSameDecisionsOnAnyNumberOfThreads) {
  Config config = SmallWorld({"rollout.samples=3"});
  DayScenario day = source_->Make(source_->Days(DaySplit::kTest)[1], 2);
  const Outcome one = Play("Rollout", config, day, 1);
  for (int threads : {2, 3}) {
    const Outcome many = Play("Rollout", config, day, threads);
    EXPECT_EQ(many.metrics.profit, one.metrics.profit) << threads << " threads";
    EXPECT_EQ(many.log.assigned, one.log.assigned) << threads << " threads";
  }
}

TEST_F(RolloutTest, SampledFuturesAreTrainDaysOtherThanTheEpisodesOwn) {
  const std::vector<Date> train = source_->Days(DaySplit::kTrain);
  const std::vector<Date> picked = SampledFutureDays(*source_, train[0], 7, 4);
  ASSERT_EQ(picked.size(), 4u);
  for (Date d : picked) {
    EXPECT_NE(d, train[0]);
    EXPECT_NE(std::find(train.begin(), train.end(), d), train.end());
  }
  EXPECT_EQ(SampledFutureDays(*source_, train[0], 7, 4), picked);  // fixed by (day, seed)
  EXPECT_EQ(SampledFutureDays(*source_, train[0], 7, 100).size(), train.size() - 1);
}

TEST_F(RolloutTest, AnEpisodeWithoutALookaheadIsRefused) {
  Config config = SmallWorld();
  ComponentContext context;
  context.config = &config;
  auto dispatcher = MakeDispatcher("rollout", context);
  auto speed = MakeSpeedController("max", context);
  SensingEnv env(config);
  EpisodeRunner runner(&env, dispatcher.get(), speed.get());
  DayScenario day = source_->Make(source_->Days(DaySplit::kTest)[0], 0);
  EXPECT_THROW(runner.Run(day), std::logic_error);
}

}  // namespace
}  // namespace tsrl
