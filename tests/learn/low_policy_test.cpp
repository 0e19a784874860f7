// The velocity controller's networks: the torch-free forward matches libtorch, checkpoints
// round-trip bit for bit, and PPO learns a tiny continuous task.

#include "learn/low_policy.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "core/infer/low_model.h"
#include "core/infer/normalizer.h"
#include "core/infer/weights.h"
#include "core/sim/observation.h"
#include "core/util/rng.h"
#include "learn/checkpoint.h"
#include "learn/gae.h"
#include "learn/ppo.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

TEST(LowPolicyExport, TheTorchFreeForwardMatchesLibtorch) {
  torch::manual_seed(3);
  const int F = SpeedObservation::kFeatures;
  LowPolicy policy(F, 256, -1.0);
  // Perturb the weights so the test is not only about near-zero heads.
  {
    torch::NoGradGuard g;
    for (auto& p : policy->parameters()) p.add_(torch::randn_like(p) * 0.1);
  }
  RunningMeanStd norm(F);
  auto data = torch::randn({500, F}) * 3 + 1;
  norm.Update(data.data_ptr<float>(), 500);
  WeightFile w;
  ExportLowPolicy(policy, norm, &w);
  testing::TempDir tmp;
  w.Save(tmp.File("policy.bin"));
  LowModel model =
      LowModel::FromWeights(WeightFile::Load(tmp.File("policy.bin")), {F, 256, 0.3, 0.7, true});
  for (int rows : {1, 3, 4, 30, 33}) {
    auto obs = torch::randn({rows, F});
    std::vector<float> x(obs.data_ptr<float>(), obs.data_ptr<float>() + obs.numel());
    const float* torch_free = model.MeansOfNormalized(x.data(), rows);
    auto ref = policy->Mean(obs);
    for (int r = 0; r < rows; ++r)
      EXPECT_NEAR(torch_free[r], ref[r][0].item<float>(), 1e-5) << rows << " rows";
  }
  // The normaliser travels with the weights.
  EXPECT_NEAR(model.normalizer().mean()[2], norm.mean()[2], 1e-5);
  EXPECT_FLOAT_EQ(static_cast<float>(model.log_std()), policy->log_std.item<float>());
}

TEST(Checkpoint, SaveLoadReproducesActionsAndOptimiserBitForBit) {
  torch::manual_seed(4);
  PpoConfig config;
  config.lr = 1e-3;
  config.minibatches = 2;
  config.epochs = 2;
  config.clip = 0.2;
  config.vf_coef = 0.5;
  LowPolicy policy(4, 16, -0.5);
  Ppo ppo(config, policy->parameters(), 1);
  auto obs = torch::randn({32, 4}), act = torch::randn({32, 1});
  EvaluateFn evaluate = [&](const torch::Tensor& i) {
    return policy->Evaluate(obs.index_select(0, i), act.index_select(0, i));
  };
  AdvantageFn adv = [](const std::vector<float>& v, std::vector<float>* a, std::vector<float>* r) {
    a->resize(v.size());
    r->resize(v.size());
    for (size_t i = 0; i < v.size(); ++i) (*a)[i] = (*r)[i] = static_cast<float>(i % 3) - 1;
  };
  ppo.Update(32, evaluate, adv, {0.0});
  RunningMeanStd norm(4);
  norm.Update(obs.data_ptr<float>(), 32);
  Rng rng(9);
  rng.Normal();
  testing::TempDir tmp;
  {
    CheckpointWriter ck;
    ck.Module("policy", *policy);
    ck.Optimizer("opt", ppo.optimizer());
    ck.Normalizer("norm", norm);
    ck.RngState("rng", rng);
    ck.Int("steps", 12345);
    ck.Save(tmp.File("ck.pt"));
  }
  LowPolicy restored(4, 16, 0.0);
  Ppo restored_ppo(config, restored->parameters(), 2);
  RunningMeanStd restored_norm(4);
  Rng restored_rng(0);
  CheckpointReader ck(tmp.File("ck.pt"));
  ck.Module("policy", *restored);
  ck.Optimizer("opt", &restored_ppo.optimizer());
  ck.Normalizer("norm", &restored_norm);
  ck.RngState("rng", &restored_rng);
  EXPECT_EQ(ck.Int("steps"), 12345);
  EXPECT_TRUE(torch::equal(restored->Mean(obs), policy->Mean(obs)));
  EXPECT_TRUE(torch::equal(restored->log_std, policy->log_std));
  EXPECT_TRUE(
      torch::equal(restored_ppo.optimizer().first_moment(), ppo.optimizer().first_moment()));
  EXPECT_EQ(restored_ppo.optimizer().steps(), ppo.optimizer().steps());
  EXPECT_EQ(restored_norm.mean(), norm.mean());
  EXPECT_EQ(restored_rng.Normal(), rng.Normal());
  // Another identical update from both keeps them identical.
  ppo.shuffle_rng().Seed(5);
  restored_ppo.shuffle_rng().Seed(5);
  ppo.Update(32, evaluate, adv, {0.1});
  EvaluateFn evaluate2 = [&](const torch::Tensor& i) {
    return restored->Evaluate(obs.index_select(0, i), act.index_select(0, i));
  };
  restored_ppo.Update(32, evaluate2, adv, {0.1});
  EXPECT_TRUE(torch::equal(restored->Mean(obs), policy->Mean(obs)));
}

// A tiny continuous task: close a distance of 5 within 10 steps, choosing a speed s in [0, 1]
// each step, paying 0.5 s^2 of "energy" per step plus 5 if the deadline passes. The best plan is
// the slowest on-time pace, s = 0.5: return 5 - 10 * 0.5 * 0.25 = 3.75; flying flat out gives
// 5 - 5 * 0.5 = 2.5.
TEST(PpoLearns, ToPaceItselfToATargetUnderAnEnergyPrice) {
  torch::manual_seed(11);
  const int kHorizon = 10, kEnvs = 16;
  const double kDistance = 5;
  PpoConfig config;
  config.gamma = 0.99;
  config.gae_lambda = 0.95;
  config.clip = 0.2;
  config.lr = 3e-3;
  config.minibatches = 4;
  config.epochs = 4;
  config.vf_coef = 0.5;
  config.max_grad_norm = 0.5;
  LowPolicy policy(2, 32, -0.5);
  Ppo ppo(config, policy->parameters(), 3);
  Rng rng(17);
  auto speed_of = [](double u) { return std::clamp((u + 1) / 2, 0.0, 1.0); };
  std::vector<double> left(kEnvs, kDistance), ep_return(kEnvs, 0);
  std::vector<int> t(kEnvs, 0);
  std::vector<double> finished;
  for (int update = 0; update < 150; ++update) {
    std::vector<float> obs, act, rew;
    std::vector<uint8_t> term;
    std::vector<int> next;
    std::vector<int> last(kEnvs, -1);
    for (int step = 0; step < 16; ++step) {
      for (int e = 0; e < kEnvs; ++e) {
        float o[2] = {static_cast<float>(left[e] / kDistance),
                      static_cast<float>(1.0 - double(t[e]) / kHorizon)};
        double mean;
        {
          torch::NoGradGuard g;
          mean = policy->Mean(torch::tensor({o[0], o[1]}).view({1, 2})).item<double>();
        }
        double u = mean + std::exp(policy->log_std.item<double>()) * rng.Normal();
        double s = speed_of(u);
        left[e] -= s;
        ++t[e];
        double r = s - 0.5 * s * s;
        bool done = left[e] <= 1e-9 || t[e] == kHorizon;
        if (done && left[e] > 1e-9) r -= 5;
        int row = static_cast<int>(rew.size());
        if (last[e] >= 0) next[last[e]] = row;
        obs.insert(obs.end(), o, o + 2);
        act.push_back(static_cast<float>(u));
        rew.push_back(static_cast<float>(r));
        term.push_back(done);
        next.push_back(-1);
        last[e] = done ? -1 : row;
        ep_return[e] += r;
        if (done) {
          finished.push_back(ep_return[e]);
          ep_return[e] = 0;
          left[e] = kDistance;
          t[e] = 0;
        }
      }
    }
    const int n = static_cast<int>(rew.size());
    auto o = torch::from_blob(obs.data(), {n, 2}, torch::kFloat32);
    auto a = torch::from_blob(act.data(), {n, 1}, torch::kFloat32);
    EvaluateFn evaluate = [&](const torch::Tensor& i) {
      return policy->Evaluate(o.index_select(0, i), a.index_select(0, i));
    };
    AdvantageFn advantages = [&](const std::vector<float>& values, std::vector<float>* adv,
                                 std::vector<float>* ret) {
      GaeInput in{rew, values, std::vector<float>(n, 0.f), term, next, {}};
      // Rows still open at the boundary bootstrap from their own value (a fair approximation).
      for (int i = 0; i < n; ++i)
        if (!term[i] && next[i] < 0) in.next_values[i] = values[i];
      ComputeGae(in, config.gamma, config.gae_lambda, adv, ret);
    };
    ppo.Update(n, evaluate, advantages, {double(update) / 150, update});
  }
  double recent = 0;
  const int k = 100;
  for (size_t i = finished.size() - k; i < finished.size(); ++i) recent += finished[i];
  recent /= k;
  // Well above flying flat out (2.5), near the optimum (3.75), with exploration noise left.
  EXPECT_GT(recent, 3.3) << "mean return of the last " << k << " episodes";
}

}  // namespace
}  // namespace tsrl
