// The TSRL dispatcher network: masks, the factorised log-probability, equivariance, the
// torch-free path against libtorch, and checkpoints.

#include "learn/tsrl_net.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <numeric>

#include "core/infer/normalizer.h"
#include "core/infer/tsrl_model.h"
#include "core/infer/weights.h"
#include "core/sim/observation.h"
#include "core/util/rng.h"
#include "learn/checkpoint.h"
#include "learn/dispatch_fixtures.h"
#include "learn/distributions.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

TsrlNet RandomNet(TsrlVariant variant, uint64_t seed) {
  torch::manual_seed(seed);
  TsrlModelInfo info;
  info.variant = variant;
  TsrlNet net(info);
  torch::NoGradGuard g;
  for (auto& p : net->parameters()) p.add_(torch::randn_like(p) * 0.05);  // heads away from ~0
  return net;
}

TsrlModel ToModel(TsrlNet& net, const Norms& nm) {
  WeightFile w;
  ExportTsrlNet(net, nm.u, nm.z, nm.g, &w);
  testing::TempDir tmp;
  w.Save(tmp.File("policy.bin"));
  return TsrlModel::FromWeights(WeightFile::Load(tmp.File("policy.bin")), net->info);
}

TEST(TsrlNet, TheTorchFreePathMatchesLibtorch) {
  Norms nm;
  for (auto variant : {TsrlVariant::kFactorised, TsrlVariant::kSingleStage}) {
    TsrlNet net = RandomNet(variant, 5);
    TsrlModel model = ToModel(net, nm);
    for (int trial = 0; trial < 4; ++trial) {
      const int n = 3 + 9 * trial, m = 4 + 5 * trial;
      DispatchObservation obs = RandomObs(n, m, 100 + trial);
      ASSERT_TRUE(obs.any_valid);
      DispatchBatch b = ToBatch(obs, nm);
      torch::NoGradGuard g;
      auto [f_u, keys, p_z] = net->Encode(b);
      EXPECT_NEAR(model.Value(obs), net->Value(b, f_u, p_z).item<double>(), 1e-4);
      if (variant == TsrlVariant::kFactorised) {
        auto in = torch::cat({f_u, p_z.unsqueeze(1).expand({1, n, net->info.embed}),
                              b.global.unsqueeze(1).expand({1, n, kFg}), UavTaskSummary(b)},
                             -1);
        auto pu = MaskedCategorical(net->uav_head1(torch::relu(net->uav_head0(in))).squeeze(-1),
                                    b.uav_mask)
                      .Probs();
        auto torch_free_u = model.UavProbabilities(obs);
        for (int i = 0; i < n; ++i) EXPECT_NEAR(torch_free_u[i], pu[0][i].item<double>(), 1e-5);
        for (int i = 0; i < n; ++i) {
          if (!obs.uav_mask[i]) continue;
          auto pz =
              torch::softmax(net->TaskLogits(b, f_u, keys, p_z, torch::tensor({int64_t(i)})), -1);
          auto torch_free_z = model.TaskProbabilities(obs, i);
          for (int k = 0; k <= m; ++k)
            EXPECT_NEAR(torch_free_z[k], pz[0][k].item<double>(), 1e-5) << i << "," << k;
        }
      } else {
        auto torch_free = model.PairProbabilities(obs);
        // Reconstruct the torch joint distribution through Evaluate on every valid pair.
        for (int i = 0; i < n; ++i)
          for (int k = 0; k <= m; ++k) {
            if (!obs.pair_mask[size_t(i) * (m + 1) + k]) {
              EXPECT_NEAR(torch_free[size_t(i) * (m + 1) + k], 0.0, 1e-12);
              continue;
            }
            auto e = net->Evaluate(b, torch::tensor({int64_t(i)}), torch::tensor({int64_t(k)}));
            EXPECT_NEAR(std::log(torch_free[size_t(i) * (m + 1) + k]), e.logp.item<double>(), 1e-4);
          }
      }
    }
  }
}

TEST(TsrlNet, TheFactorisedLogProbIsTheSumOfItsParts) {
  Norms nm;
  TsrlNet net = RandomNet(TsrlVariant::kFactorised, 6);
  TsrlModel model = ToModel(net, nm);
  DispatchObservation obs = RandomObs(6, 7, 3);
  DispatchBatch b = ToBatch(obs, nm);
  auto pu = model.UavProbabilities(obs);
  torch::NoGradGuard g;
  for (int i = 0; i < 6; ++i) {
    if (!obs.uav_mask[i]) continue;
    auto pz = model.TaskProbabilities(obs, i);
    for (int k = 0; k <= 7; ++k) {
      if (!obs.pair_mask[size_t(i) * 8 + k]) continue;
      auto e = net->Evaluate(b, torch::tensor({int64_t(i)}), torch::tensor({int64_t(k)}));
      EXPECT_NEAR(e.logp.item<double>(), std::log(pu[i]) + std::log(pz[k]), 1e-4);
    }
  }
}

TEST(TsrlNet, NeverChoosesAnInvalidPairAndTheNullActionIsAlwaysThere) {
  Norms nm;
  for (auto variant : {TsrlVariant::kFactorised, TsrlVariant::kSingleStage}) {
    TsrlNet net = RandomNet(variant, 7);
    TsrlModel model = ToModel(net, nm);
    Rng rng(1);
    for (int trial = 0; trial < 60; ++trial) {
      DispatchObservation obs = RandomObs(8, 10, 200 + trial, trial % 3 == 0 ? 0.05 : 0.4);
      if (!obs.any_valid) continue;
      for (bool greedy : {true, false}) {
        MacroAction a = model.Decide(obs, greedy, &rng);
        ASSERT_TRUE(obs.uav_mask[a.uav]);
        if (a.task != MacroAction::kNoTask) {
          ASSERT_TRUE(obs.PairValid(a.uav, a.task));
        }
      }
    }
    // Only the null action valid for every valid UAV: finite, and null is taken.
    DispatchObservation only_null = RandomObs(5, 6, 9, 0.0);
    for (int i = 0; i < 5; ++i) only_null.uav_mask[i] = only_null.pair_mask[size_t(i) * 7] = 1;
    only_null.any_valid = true;
    MacroAction a = model.Decide(only_null, false, &rng);
    EXPECT_EQ(a.task, MacroAction::kNoTask);
    DispatchBatch b = ToBatch(only_null, nm);
    torch::NoGradGuard g;
    auto e = net->Evaluate(b, torch::tensor({int64_t(2)}), torch::tensor({int64_t(0)}));
    EXPECT_TRUE(std::isfinite(e.logp.item<double>()));
    EXPECT_TRUE(std::isfinite(e.entropy.item<double>()));
    EXPECT_TRUE(std::isfinite(e.value.item<double>()));
  }
}

TEST(TsrlNet, PermutingUavOrTaskRowsPermutesTheOutputs) {
  Norms nm;
  TsrlNet net = RandomNet(TsrlVariant::kFactorised, 8);
  TsrlModel model = ToModel(net, nm);
  const int n = 6, m = 5;
  DispatchObservation obs = RandomObs(n, m, 11, 0.7);
  std::vector<int> up = {3, 0, 5, 1, 4, 2}, tp = {2, 4, 0, 3, 1};
  DispatchObservation perm = obs;
  for (int i = 0; i < n; ++i) {
    int src = up[i];
    std::copy(obs.uav.begin() + src * kFu, obs.uav.begin() + (src + 1) * kFu,
              perm.uav.begin() + i * kFu);
    perm.uav_mask[i] = obs.uav_mask[src];
    perm.pair_mask[i * (m + 1)] = obs.pair_mask[src * (m + 1)];
    for (int j = 0; j < m; ++j) {
      perm.pair_mask[i * (m + 1) + j + 1] = obs.pair_mask[src * (m + 1) + tp[j] + 1];
      perm.added_distance_m[i * m + j] = obs.added_distance_m[src * m + tp[j]];
    }
  }
  for (int j = 0; j < m; ++j) {
    std::copy(obs.task.begin() + tp[j] * kFz, obs.task.begin() + (tp[j] + 1) * kFz,
              perm.task.begin() + j * kFz);
    perm.task_mask[j] = obs.task_mask[tp[j]];
  }
  auto pu = model.UavProbabilities(obs), pu_perm = model.UavProbabilities(perm);
  for (int i = 0; i < n; ++i) EXPECT_NEAR(pu_perm[i], pu[up[i]], 1e-6);
  EXPECT_NEAR(model.Value(perm), model.Value(obs), 1e-5);
  for (int i = 0; i < n; ++i) {
    if (!obs.uav_mask[up[i]]) continue;
    auto pz = model.TaskProbabilities(obs, up[i]), pz_perm = model.TaskProbabilities(perm, i);
    EXPECT_NEAR(pz_perm[0], pz[0], 1e-6);  // null stays first
    for (int j = 0; j < m; ++j) EXPECT_NEAR(pz_perm[j + 1], pz[tp[j] + 1], 1e-6);
  }
}

TEST(TsrlNet, CheckpointRoundTripKeepsTheOutputs) {
  Norms nm;
  TsrlNet net = RandomNet(TsrlVariant::kFactorised, 9);
  DispatchObservation obs = RandomObs(5, 5, 12);
  DispatchBatch b = ToBatch(obs, nm);
  testing::TempDir tmp;
  {
    CheckpointWriter ck;
    ck.Module("net", *net);
    ck.Save(tmp.File("ck.pt"));
  }
  TsrlNet restored = RandomNet(TsrlVariant::kFactorised, 10);
  CheckpointReader ck(tmp.File("ck.pt"));
  ck.Module("net", *restored);
  torch::NoGradGuard g;
  auto uav = torch::tensor({int64_t(0)}), key = torch::tensor({int64_t(0)});
  for (int i = 0; i < 5; ++i)
    if (obs.uav_mask[i]) uav = torch::tensor({int64_t(i)});
  auto a = net->Evaluate(b, uav, key), c = restored->Evaluate(b, uav, key);
  EXPECT_TRUE(torch::equal(a.logp, c.logp));
  EXPECT_TRUE(torch::equal(a.value, c.value));
}

}  // namespace
}  // namespace tsrl
