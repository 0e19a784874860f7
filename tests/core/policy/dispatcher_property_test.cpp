// Generic properties every registered method must have (OpenSpiel-style): played over random
// days and seeds of a synthetic city, nothing breaks the simulator's invariants, the masks are
// respected (the simulator throws on an invalid pair), no task is done twice, and reruns are
// identical.

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "core/eval/episode.h"
#include "core/policy/heuristics.h"
#include "core/policy/learned_methods.h"
#include "core/policy/registry.h"
#include "core/sim/scenario.h"
#include "core/util/rng.h"
#include "core/util/sha256.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

class InvariantChecker : public EventSink {
 public:
  void OnEvent(const SimEvent& e) override {
    stream_.Update(std::string(EventTypeName(e.type)) + std::to_string(e.t_min) + "," +
                   std::to_string(e.uav) + "," + std::to_string(e.order) + "," +
                   std::to_string(e.task) + ";");
    if (e.type == EventType::kSensingDone) {
      EXPECT_TRUE(sensed_.insert(e.task).second) << "task done twice";
    }
    if (e.type == EventType::kOrderDelivered) {
      EXPECT_TRUE(delivered_.insert(e.order).second) << "order delivered twice";
    }
    EXPECT_GE(e.t_min, last_step_end_ - 5 - 1e-9);
  }
  void OnMicroStepEnd(const SensingEnv& env) override {
    last_step_end_ = env.now();
    double step_energy = 0;
    for (int i = 0; i < env.num_uavs(); ++i) {
      const double b = env.uav_battery_j(i);
      EXPECT_GE(b, 0);
      EXPECT_LE(b, env.battery_capacity_j() + 1e-6);
      UavStatus s = env.uav_status(i);
      EXPECT_EQ(IsLanded(s), env.uav_route(i).empty()) << UavStatusName(s);
      if (!env.uav_route(i).empty()) {
        EXPECT_EQ(env.uav_route(i).back().kind, WaypointKind::kDepot);
      }
      if (stranded_.size() < size_t(env.num_uavs())) stranded_.resize(env.num_uavs(), false);
      if (stranded_[i]) {
        EXPECT_EQ(env.uav_step(i).energy_j, 0) << "a stranded UAV spent energy";
      }
      if (env.uav_stranded(i)) {
        EXPECT_EQ(b, 0);
      }
      stranded_[i] = env.uav_stranded(i);
      EXPECT_EQ(s == UavStatus::kDelivering,
                env.uav_carried_order(i) >= 0 && s != UavStatus::kLowBatteryReturn)
          << UavStatusName(s);
      EXPECT_LE(env.uav_step(i).flight_min, 5 + 1e-9);
      EXPECT_LE(env.uav_step(i).airspeed_mpm, env.max_airspeed_mpm() + 1e-9);
      step_energy += env.uav_step(i).energy_j;
      battery_sum_ = i == 0 ? b : battery_sum_ + b;
    }
    energy_sum_ += step_energy;
  }
  std::string Digest() { return stream_.HexDigest(); }
  double energy_sum_ = 0, battery_sum_ = 0, last_step_end_ = 0;

 private:
  Sha256 stream_;
  std::set<int> sensed_, delivered_;
  std::vector<bool> stranded_;
};

struct Played {
  EpisodeMetrics metrics;
  std::string digest;
};

Played Play(const std::string& method_name, const ScenarioSource& source, Date date, uint64_t seed,
            int uavs, const std::string& models) {
  const MethodSpec& m = FindMethod(method_name);
  Config config = source.config();
  config.uav.count = uavs;
  config.rollout.samples = 2;  // the planners: quick, but forks of every kind
  ComponentContext context;
  context.config = &config;
  context.low_dir = models + "/low";
  context.model_dir = models + "/" + m.dispatcher;
  auto dispatcher = MakeDispatcher(m.dispatcher, context);
  auto speed = MakeSpeedController(m.speed, context);
  SensingEnv env(config);
  EpisodeRunner runner(&env, dispatcher.get(), speed.get());
  runner.EnablePlanning({&source, [&] { return MakeSpeedController(m.speed, context); }, nullptr});
  DayScenario day = source.Make(date, seed);
  InvariantChecker checker;
  EpisodeOutcome out = runner.Run(day, &checker);
  const EpisodeMetrics& mt = out.metrics;
  // Accounting: energy, orders, tasks.
  EXPECT_NEAR(checker.energy_sum_, mt.energy_j, 1e-6 * std::max(1.0, mt.energy_j));
  EXPECT_NEAR(uavs * env.battery_capacity_j() - checker.battery_sum_, mt.energy_j - mt.charged_j,
              1e-6 * env.battery_capacity_j());
  EXPECT_EQ(mt.orders_done + mt.orders_unserved(), mt.orders_total);
  EXPECT_LE(mt.orders_late, mt.orders_done);
  EXPECT_EQ(mt.sensing_done + mt.sensing_expired(), mt.sensing_total);
  EXPECT_EQ(mt.orders_total, static_cast<int>(day.orders.size()));
  EXPECT_LE(mt.uavs_stranded, uavs);
  EXPECT_LE(mt.profit, mt.upper_bound + 1e-9);
  EXPECT_NEAR(mt.profit, mt.sensing_profit + mt.delivery_profit - mt.energy_cost, 1e-9);
  return {mt, checker.Digest()};
}

class EveryMethod : public ::testing::TestWithParam<std::string> {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    testing::MakeSyntheticCity(dir_->path(), 6, "hangzhou");
    // Untrained learned components (tsrl init-model), so every registered method can fly.
    models_ = testing::UntrainedModel("low").empty() ? "" : dir_->File("models");
    if (!models_.empty()) {
      testing::CopyUntrainedModel("low", models_ + "/low");
      for (const LearnedMethod& m : LearnedMethods())
        if (m.network == m.name) testing::CopyUntrainedModel(m.name, models_ + "/" + m.name);
    }
    source_ = new ScenarioSource(ScenarioSource::FromCityFolder(
        LoadConfigOver(dir_->File("config.yaml"), {}, {}), dir_->path()));
  }
  static void TearDownTestSuite() {
    delete source_;
    delete dir_;
  }
  static testing::TempDir* dir_;
  static ScenarioSource* source_;
  static std::string models_;  // empty without libtorch: the learned methods skip
};
testing::TempDir* EveryMethod::dir_ = nullptr;
std::string EveryMethod::models_;
ScenarioSource* EveryMethod::source_ = nullptr;

TEST_P(EveryMethod, KeepsTheInvariantsOverRandomDaysAndSeeds) {
  if (FindMethod(GetParam()).learned() && models_.empty())
    GTEST_SKIP() << "tsrl built without libtorch: no untrained models";
  Rng rng(HashString(GetParam()));
  const auto& days = source_->city().days;
  for (int trial = 0; trial < 4; ++trial) {
    Date date = days[rng.UniformInt(days.size())].date;
    uint64_t seed = rng.UniformInt(1000);
    int uavs = trial % 2 ? 30 : 5;  // a tight fleet too, to exercise queues and forced returns
    SCOPED_TRACE(FormatIsoDate(date) + " seed " + std::to_string(seed) + " uavs " +
                 std::to_string(uavs));
    Played a = Play(GetParam(), *source_, date, seed, uavs, models_);
    Played b = Play(GetParam(), *source_, date, seed, uavs, models_);
    EXPECT_EQ(a.digest, b.digest) << "rerun differs";
    EXPECT_EQ(a.metrics.profit, b.metrics.profit);
    EXPECT_GT(a.metrics.orders_done, 0);
  }
}

std::vector<std::string> AllRegisteredMethods() {
  std::vector<std::string> names;
  for (const auto& m : Methods()) names.push_back(m.name);
  return names;
}

INSTANTIATE_TEST_SUITE_P(Registered, EveryMethod, ::testing::ValuesIn(AllRegisteredMethods()),
                         [](const auto& info) {
                           std::string n;
                           for (char c : info.param)
                             n += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
                           return n;
                         });

// The observation's masks (with the shortcut for idle UAVs) agree with the direct rule check.
TEST_F(EveryMethod, ObservationMasksEqualTheDirectValidityCheck) {
  Config config = source_->config();
  config.uav.count = 12;
  DayScenario day = source_->Make(source_->city().days[1].date, 3);
  SensingEnv env(config);
  env.set_planning_airspeed(0.7 * env.max_airspeed_mpm());  // two-speed planning (range mode)
  env.Reset(day);
  SensingFirstGreedy sfg;
  DispatchObservation obs;
  std::vector<double> airspeed(config.uav.count, env.max_airspeed_mpm());
  int checked = 0, valid = 0;
  while (!env.done()) {
    if (env.at_macro_step()) {
      env.BuildDispatchObservation(&obs);
      for (int i = 0; i < env.num_uavs(); ++i)
        for (int j = 0; j < env.num_tasks(); ++j) {
          ASSERT_EQ(obs.PairValid(i, j), env.IsValidPair(i, j)) << "uav " << i << " task " << j;
          valid += obs.PairValid(i, j);
          ++checked;
        }
      if (obs.any_valid) env.ApplyDispatch(sfg.Decide(obs));
    }
    env.MicroStep(airspeed);
  }
  EXPECT_GT(valid, 0);
  EXPECT_GT(checked, valid);
}

TEST(Registry, UnknownNamesListTheRegisteredOnes) {
  try {
    FindMethod("greedy");
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("Random, SFG, DFG"), std::string::npos) << e.what();
  }
  EXPECT_EQ(FindMethod("sfg").name, "SFG");
  // One spelling rule for every method name (the learned methods' too).
  for (const char* spelling : {"w/o SR", "wo-sr", "WO_SR", "w/o  sr"})
    EXPECT_EQ(FindMethod(spelling).name, "w/o SR") << spelling;
  EXPECT_EQ(FindMethod("d2sn").name, FindLearnedMethod("D2SN").label);
  EXPECT_THROW(MakeDispatcher("nope", {}), std::exception);
}

}  // namespace
}  // namespace tsrl
