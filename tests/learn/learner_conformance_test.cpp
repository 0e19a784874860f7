// One generic test for every registered learner (OpenSpiel's "one test for every game"): each
// learned dispatcher's libtorch network and its torch-free policy, built by name from the two
// lists (learn/learners.cpp, core/policy/learned_methods.cpp), must agree and be well-behaved.

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "core/eval/episode.h"
#include "core/infer/weights.h"
#include "core/policy/heuristics.h"
#include "core/policy/learned_dispatch.h"
#include "core/policy/learned_methods.h"
#include "core/sim/env.h"
#include "core/sim/scenario.h"
#include "core/util/byte_stream.h"
#include "learn/checkpoint.h"
#include "learn/dispatch_fixtures.h"
#include "learn/learners.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

Config SmallConfig() {
  Config c = LoadConfig({}, {});
  c.high.embed = 32;
  c.high.hidden = 32;
  c.high.head_hidden = 32;
  c.high.heads = 4;
  return c;
}

class EveryLearner : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    torch::manual_seed(HashString(GetParam()) & 0xffff);
    learner_ = MakeLearner(FindLearnedMethod(GetParam()), SmallConfig());
    torch::NoGradGuard g;
    for (auto& p : learner_->module().parameters())  // heads away from their ~uniform start
      p.add_(torch::randn_like(p) * 0.05);
    policy_ = Export(*learner_);
  }
  // The learner exported to policy.bin and read back through its method's loader.
  std::unique_ptr<DispatchPolicy> Export(DispatchLearner& learner) {
    WeightFile w;
    learner.ExportWeights(&w);
    ExportNormalizers(norms_.u, norms_.z, norms_.g, &w);
    testing::TempDir tmp;
    w.Save(tmp.File("policy.bin"));
    ModelCard card;
    card.dispatcher = GetParam();
    card.architecture = learner.Architecture();
    card.path = tmp.File("model.yaml");
    return FindLearnedMethod(GetParam()).load(WeightFile::Load(tmp.File("policy.bin")), card);
  }
  double TorchLogProb(DispatchLearner& learner, const DispatchObservation& obs, MacroAction a) {
    torch::NoGradGuard g;
    auto uav = torch::tensor({int64_t(a.uav)});
    auto key = torch::tensor({int64_t(a.task == MacroAction::kNoTask ? 0 : a.task + 1)});
    DispatchBatch b = ToBatch(obs, norms_);
    // What the policy keeps beside the observation (DyPS: the UAV's role), as the trainer stores
    // it.
    std::vector<float> context(policy_->ContextWidth());
    if (!context.empty()) policy_->RowContext(a, context.data());
    b.context = torch::tensor(context).view({1, static_cast<int64_t>(context.size())});
    return learner.Evaluate(b, uav, key).logp.item<double>();
  }
  Norms norms_;
  std::unique_ptr<DispatchLearner> learner_;
  std::unique_ptr<DispatchPolicy> policy_;
};

bool Allowed(const DispatchObservation& obs, MacroAction a) {
  if (a.uav < 0 || a.uav >= obs.num_uavs || !obs.uav_mask[a.uav]) return false;
  return a.task == MacroAction::kNoTask || obs.PairValid(a.uav, a.task);
}

TEST_P(EveryLearner, NeverDecidesWhatTheMasksForbid) {
  Rng rng(5);
  for (int trial = 0; trial < 30; ++trial) {
    DispatchObservation obs =
        RandomObs(2 + trial % 6, 1 + trial % 9, 100 + trial, trial % 3 == 0 ? 0.1 : 0.5);
    if (!obs.any_valid) continue;
    for (int k = 0; k < 20; ++k) {
      MacroAction a = policy_->Decide(obs, /*greedy=*/k == 0, &rng);
      ASSERT_FALSE(a.is_stop()) << "Stop() as a macro step's first decision";
      EXPECT_TRUE(Allowed(obs, a)) << "uav " << a.uav << " task " << a.task;
    }
  }
}

TEST_P(EveryLearner, TheTorchFreeLogProbEqualsTheLearners) {
  Rng rng(6);
  for (int trial = 0; trial < 12; ++trial) {
    DispatchObservation obs = RandomObs(3 + trial % 4, 2 + trial % 6, 200 + trial);
    if (!obs.any_valid) continue;
    for (int k = 0; k < 5; ++k) {
      MacroAction a = policy_->Decide(obs, /*greedy=*/false, &rng);
      const double torch_free = policy_->LogProb(obs, a);
      // float32 through two transformer stacks: 1e-5 relative to the log-probability.
      EXPECT_NEAR(torch_free, TorchLogProb(*learner_, obs, a), 1e-5 * (1 + std::abs(torch_free)))
          << "uav " << a.uav << " task " << a.task;
      EXPECT_LE(torch_free, 1e-9);
    }
  }
}

// obs with its task rows in the order `order` (new row k is old task order[k]).
DispatchObservation PermuteTasks(const DispatchObservation& obs, const std::vector<int>& order) {
  DispatchObservation p = obs;
  const int n = obs.num_uavs, m = obs.num_tasks;
  for (int k = 0; k < m; ++k) {
    const int j = order[k];
    std::copy_n(&obs.task[size_t(j) * kFz], kFz, &p.task[size_t(k) * kFz]);
    p.task_mask[k] = obs.task_mask[j];
    for (int i = 0; i < n; ++i) {
      p.pair_mask[size_t(i) * (m + 1) + k + 1] = obs.pair_mask[size_t(i) * (m + 1) + j + 1];
      p.added_distance_m[size_t(i) * m + k] = obs.added_distance_m[size_t(i) * m + j];
      p.distance_m[size_t(i) * m + k] = obs.distance_m[size_t(i) * m + j];
    }
  }
  return p;
}

// obs with its UAV rows in the order `order` (new row r is old UAV order[r]).
DispatchObservation PermuteUavs(const DispatchObservation& obs, const std::vector<int>& order) {
  DispatchObservation p = obs;
  const int n = obs.num_uavs, m = obs.num_tasks;
  for (int r = 0; r < n; ++r) {
    const int i = order[r];
    std::copy_n(&obs.uav[size_t(i) * kFu], kFu, &p.uav[size_t(r) * kFu]);
    p.uav_mask[r] = obs.uav_mask[i];
    p.carrying[r] = obs.carrying[i];
    std::copy_n(&obs.pair_mask[size_t(i) * (m + 1)], m + 1, &p.pair_mask[size_t(r) * (m + 1)]);
    std::copy_n(&obs.added_distance_m[size_t(i) * m], m, &p.added_distance_m[size_t(r) * m]);
    std::copy_n(&obs.distance_m[size_t(i) * m], m, &p.distance_m[size_t(r) * m]);
  }
  return p;
}

TEST_P(EveryLearner, PermutingTheRowsPermutesTheLogProbs) {
  const bool uavs_too = FindLearnedMethod(GetParam()).uav_equivariant;
  Rng rng(9);
  int checked = 0;
  for (int trial = 0; trial < 6; ++trial) {
    DispatchObservation obs = RandomObs(4, 5, 600 + trial, 0.7);
    if (!obs.any_valid) continue;
    std::vector<int> tasks = {3, 0, 4, 1, 2}, uavs = {2, 3, 1, 0};
    DispatchObservation by_task = PermuteTasks(obs, tasks);
    DispatchObservation by_uav = PermuteUavs(obs, uavs);
    std::vector<int> task_at(5), uav_at(4);  // old index -> new row
    for (int k = 0; k < 5; ++k) task_at[tasks[k]] = k;
    for (int r = 0; r < 4; ++r) uav_at[uavs[r]] = r;
    for (int i = 0; i < 4; ++i) {
      if (!obs.uav_mask[i]) continue;
      for (int j = -1; j < 5; ++j) {
        if (j >= 0 && !obs.PairValid(i, j)) continue;
        const double lp = policy_->LogProb(obs, {i, j});
        const double tol = 1e-5 * (1 + std::abs(lp));
        auto same = [&](double permuted, const char* what) {
          if (std::isinf(lp))  // a decision the method never makes (SMORE's null)
            EXPECT_EQ(permuted, lp) << what << ": uav " << i << " task " << j;
          else
            EXPECT_NEAR(permuted, lp, tol) << what << ": uav " << i << " task " << j;
        };
        same(policy_->LogProb(by_task, {i, j < 0 ? j : task_at[j]}), "tasks permuted");
        if (uavs_too) same(policy_->LogProb(by_uav, {uav_at[i], j}), "UAVs permuted");
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 10);
}

TEST_P(EveryLearner, SamplingFollowsTheLogProb) {
  // The sampled frequencies of the first decision match exp(log-prob) (4 sigma).
  DispatchObservation obs = RandomObs(3, 4, 301, 0.8);
  ASSERT_TRUE(obs.any_valid);
  std::map<std::pair<int, int>, int> count;
  Rng rng(7);
  const int draws = 4000;
  for (int k = 0; k < draws; ++k) {
    MacroAction a = policy_->Decide(obs, false, &rng);
    ++count[{a.uav, a.task}];
  }
  for (const auto& [pair, n] : count) {
    const double p = std::exp(policy_->LogProb(obs, {pair.first, pair.second}));
    EXPECT_NEAR(double(n) / draws, p, 4 * std::sqrt(p * (1 - p) / draws) + 1e-3);
  }
}

TEST_P(EveryLearner, NoNanWhenOnlyTheNullActionIsLeft) {
  DispatchObservation obs = RandomObs(4, 5, 400);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 5; ++j) obs.pair_mask[size_t(i) * 6 + j + 1] = 0;
    obs.pair_mask[size_t(i) * 6] = obs.uav_mask[i] = i == 2;  // one UAV, null only
  }
  obs.any_valid = true;
  DispatchBatch b = ToBatch(obs, norms_);
  PolicyEval e = learner_->Evaluate(b, torch::tensor({int64_t(2)}), torch::tensor({int64_t(0)}));
  EXPECT_TRUE(std::isfinite(e.logp.item<double>()));
  EXPECT_TRUE(std::isfinite(e.entropy.item<double>()));
  EXPECT_TRUE(std::isfinite(e.value.item<double>()));
  e.logp.sum().backward();
  for (auto& p : learner_->module().parameters())
    if (p.grad().defined()) {
      EXPECT_TRUE(torch::isfinite(p.grad()).all().item<bool>());
    }
  Rng rng(8);
  MacroAction a = policy_->Decide(obs, false, &rng);
  EXPECT_EQ(a.uav, 2);
  EXPECT_EQ(a.task, MacroAction::kNoTask);
}

TEST_P(EveryLearner, CheckpointAndExportRoundTripKeepTheOutputs) {
  testing::TempDir tmp;
  CheckpointWriter ck;
  ck.Module("net", learner_->module());
  ck.Save(tmp.File("ck.pt"));
  torch::manual_seed(12345);
  std::unique_ptr<DispatchLearner> fresh =
      MakeLearner(FindLearnedMethod(GetParam()), SmallConfig());
  CheckpointReader in(tmp.File("ck.pt"));
  in.Module("net", fresh->module());
  std::unique_ptr<DispatchPolicy> again = Export(*fresh);
  for (int trial = 0; trial < 6; ++trial) {
    DispatchObservation obs = RandomObs(4, 6, 500 + trial);
    if (!obs.any_valid) continue;
    Rng r1(trial), r2(trial);
    MacroAction a = policy_->Decide(obs, false, &r1), b = again->Decide(obs, false, &r2);
    EXPECT_EQ(a.uav, b.uav);
    EXPECT_EQ(a.task, b.task);
    EXPECT_DOUBLE_EQ(TorchLogProb(*learner_, obs, a), TorchLogProb(*fresh, obs, a));
  }
}

TEST_P(EveryLearner, PlaysWholeDaysWithinTheMasks) {
  // The simulator throws on a decision its masks forbid; reruns must be identical.
  testing::TempDir city;
  testing::MakeSyntheticCity(city.path(), 3, "hangzhou", {"uav.count=6", "sensing.count=12"});
  Config config = LoadConfigOver(city.File("config.yaml"), {}, {});
  ScenarioSource source = ScenarioSource::FromCityFolder(config, city.path());
  const Date day = source.city().days.front().date;
  auto play = [&](uint64_t seed) {
    SensingEnv env(config);
    LearnedDispatcher dispatcher(policy_->Clone(), /*sample=*/true);
    MaxSpeedController speed;
    EpisodeRunner runner(&env, &dispatcher, &speed);
    return runner.Run(source.Make(day, seed)).metrics;
  };
  for (uint64_t seed : {1u, 2u}) {
    EpisodeMetrics a = play(seed), b = play(seed);
    EXPECT_EQ(a.profit, b.profit);
    EXPECT_EQ(a.sensing_done, b.sensing_done);
    EXPECT_GT(a.orders_done, 0);
  }
}

// Every network once, by the learned method that owns it.
std::vector<std::string> LearnerNames() {
  std::vector<std::string> names;
  for (const auto& [network, factory] : LearnerFactories()) names.push_back(network);
  return names;
}

INSTANTIATE_TEST_SUITE_P(Registered, EveryLearner, ::testing::ValuesIn(LearnerNames()),
                         [](const auto& info) {
                           std::string n;
                           for (char c : info.param) n += std::isalnum(c) ? c : '_';
                           return n;
                         });

TEST(Learners, EveryDescriptorHasItsNetworkAndEveryNetworkItsOwnDescriptor) {
  for (const auto& m : LearnedMethods()) {
    EXPECT_EQ(LearnerFactories().count(m.network), 1u) << m.name;
    EXPECT_NO_THROW(MakeLearner(m, SmallConfig())) << m.name;
  }
  for (const auto& [network, factory] : LearnerFactories()) {
    const LearnedMethod& owner = FindLearnedMethod(network);
    EXPECT_EQ(owner.network, network) << "network " << network << " has no method of its name";
  }
}

// A method declared stateful keeps episode state (DispatchPolicy::SaveState writes it), and one
// declared stateless keeps none: the trainer's checkpoints rely on the flag being true.
TEST_P(EveryLearner, DeclaredStateMatchesWhatThePolicyKeeps) {
  DispatchObservation obs = RandomObs(4, 5, 77);
  policy_->Reset(3);
  Rng rng(1);
  if (obs.any_valid) policy_->Decide(obs, false, &rng);
  ByteWriter state;
  policy_->SaveState(&state);
  EXPECT_EQ(!state.bytes().empty(), FindLearnedMethod(GetParam()).stateful);
}

}  // namespace
}  // namespace tsrl
