// PPO building blocks against closed forms and hand-computed examples.

#include "learn/ppo.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "core/infer/normalizer.h"
#include "learn/distributions.h"
#include "learn/gae.h"
#include "learn/low_policy.h"

namespace tsrl {
namespace {

// Agent A: rows 0, 2, 3 (row 3 terminal). Agent B: rows 1, 4; row 4 is cut by the time limit
// (not terminal) and bootstraps from next_value 10. gamma 0.9, lambda 0.8.
TEST(Gae, MatchesAHandComputedExampleWithATerminalAndATruncation) {
  GaeInput in;
  in.rewards = {1, 2, 0, 3, 1};
  in.values = {0.5f, 1, 2, 1, 4};
  in.next_values = {0, 0, 0, 99, 10};  // 99 must be ignored: row 3 is terminal
  in.terminal = {0, 0, 0, 1, 0};
  in.next_index = {2, 4, 3, -1, -1};
  std::vector<float> adv, ret;
  ComputeGae(in, 0.9, 0.8, &adv, &ret);
  // Agent A: d3 = 3 - 1 = 2; d2 = 0 + 0.9*1 - 2 = -1.1; d0 = 1 + 0.9*2 - 0.5 = 2.3
  //   A3 = 2; A2 = -1.1 + 0.72*2 = 0.34; A0 = 2.3 + 0.72*0.34 = 2.5448
  // Agent B: d4 = 1 + 0.9*10 - 4 = 6; d1 = 2 + 0.9*4 - 1 = 4.6; A4 = 6; A1 = 4.6 + 0.72*6 = 8.92
  EXPECT_NEAR(adv[3], 2.0, 1e-6);
  EXPECT_NEAR(adv[2], 0.34, 1e-6);
  EXPECT_NEAR(adv[0], 2.5448, 1e-5);
  EXPECT_NEAR(adv[4], 6.0, 1e-6);
  EXPECT_NEAR(adv[1], 8.92, 1e-5);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(ret[i], adv[i] + in.values[i], 1e-6);
}

TEST(Gaussian, LogProbAndEntropyMatchTheClosedForm) {
  auto mean = torch::tensor({{0.5f}, {-1.0f}});
  auto log_std = torch::tensor({std::log(0.3f)});
  auto action = torch::tensor({{0.2f}, {0.0f}});
  auto lp = GaussianLogProb(mean, log_std, action);
  auto expect = [](double x, double mu, double sd) {
    return -0.5 * std::pow((x - mu) / sd, 2) - std::log(sd) - 0.5 * std::log(2 * M_PI);
  };
  EXPECT_NEAR(lp[0].item<double>(), expect(0.2, 0.5, 0.3), 1e-5);
  EXPECT_NEAR(lp[1].item<double>(), expect(0.0, -1.0, 0.3), 1e-5);
  auto h = GaussianEntropy(log_std, 2);
  EXPECT_NEAR(h[1].item<double>(), 0.5 * std::log(2 * M_PI * M_E * 0.09), 1e-5);
}

TEST(MaskedCategorical, IgnoresMaskedEntriesAndNeverGivesNaN) {
  auto logits = torch::tensor(
      {{1.0f, 2.0f, 3.0f, 50.0f}, {0.0f, 0.0f, 0.0f, 0.0f}, {1.0f, 1.0f, 1.0f, 1.0f}});
  auto mask = torch::tensor({{1, 1, 1, 0}, {0, 1, 0, 0}, {0, 0, 0, 0}}).to(torch::kBool);
  MaskedCategorical d(logits, mask);
  // Row 0: softmax over (1, 2, 3); the masked 50 contributes nothing.
  double z = std::exp(1.0) + std::exp(2.0) + std::exp(3.0);
  EXPECT_NEAR(d.LogProb(torch::tensor({2, 1, 0}))[0].item<double>(), 3 - std::log(z), 1e-5);
  double h = 0;
  for (double l : {1.0, 2.0, 3.0}) h -= std::exp(l) / z * (l - std::log(z));
  EXPECT_NEAR(d.Entropy()[0].item<double>(), h, 1e-5);
  EXPECT_NEAR(d.Probs()[0][3].item<double>(), 0.0, 1e-12);
  // Row 1: a single valid entry: probability 1, entropy 0.
  EXPECT_NEAR(d.LogProb(torch::tensor({2, 1, 0}))[1].item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(d.Entropy()[1].item<double>(), 0.0, 1e-6);
  EXPECT_EQ(d.Argmax()[1].item<int64_t>(), 1);
  // Row 2: nothing valid: finite everywhere.
  EXPECT_TRUE(torch::isfinite(d.log_probs()).all().item<bool>());
  EXPECT_TRUE(torch::isfinite(d.Entropy()).all().item<bool>());
}

TEST(RunningMeanStd, MergeEqualsOneShot) {
  torch::manual_seed(0);
  auto data = torch::randn({1000, 3}) * 2 + 5;
  std::vector<float> all(data.data_ptr<float>(), data.data_ptr<float>() + data.numel());
  RunningMeanStd one(3, 0), a(3, 0), b(3, 0), c(3, 0);
  one.Update(all.data(), 1000);
  a.Update(all.data(), 300);
  b.Update(all.data() + 300 * 3, 650);
  c.Update(all.data() + 950 * 3, 50);
  a.Merge(b);
  a.Merge(c);
  auto mean = data.to(torch::kFloat64).mean(0),
       var = data.to(torch::kFloat64).var(0, /*unbiased=*/false);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(a.mean()[k], one.mean()[k], 1e-9);
    EXPECT_NEAR(a.var()[k], one.var()[k], 1e-9);
    EXPECT_NEAR(one.mean()[k], mean[k].item<double>(), 1e-5);
    EXPECT_NEAR(one.var()[k], var[k].item<double>(), 1e-4);
  }
  EXPECT_EQ(a.count(), 1000);
}

TEST(Ppo, ImportanceRatioIsExactlyOneOnTheFirstMinibatchOfTheFirstEpoch) {
  torch::manual_seed(1);
  LowPolicy policy(5, 32, -0.5);
  PpoConfig config;
  config.gamma = 0.99;
  config.gae_lambda = 0.95;
  config.clip = 0.2;
  config.lr = 1e-3;
  config.minibatches = 4;
  config.epochs = 3;
  config.vf_coef = 0.5;
  config.max_grad_norm = 0.5;
  Ppo ppo(config, policy->parameters(), 7);
  const int n = 256;
  auto obs = torch::randn({n, 5});
  auto act = torch::randn({n, 1});
  auto rewards = torch::randn({n});
  EvaluateFn evaluate = [&](const torch::Tensor& index) {
    return policy->Evaluate(obs.index_select(0, index), act.index_select(0, index));
  };
  AdvantageFn advantages = [&](const std::vector<float>& values, std::vector<float>* adv,
                               std::vector<float>* ret) {
    adv->resize(n);
    ret->resize(n);
    for (int i = 0; i < n; ++i) {
      (*adv)[i] = rewards[i].item<float>() - values[i];
      (*ret)[i] = rewards[i].item<float>();
    }
  };
  auto before = policy->Mean(obs).detach().clone();
  PpoStats s = ppo.Update(n, evaluate, advantages, {0.0});
  EXPECT_EQ(s.first_ratio_max_deviation, 0.0);
  EXPECT_EQ(s.gradient_steps, 12);
  EXPECT_GT((policy->Mean(obs) - before).abs().max().item<double>(),
            0.0);  // it did learn something
  EXPECT_TRUE(std::isfinite(s.approx_kl));
  // A second update starts from new weights and is again exactly on-policy.
  EXPECT_EQ(ppo.Update(n, evaluate, advantages, {0.5}).first_ratio_max_deviation, 0.0);
}

TEST(Ppo, AnnealsTheLearningRate) {
  LowPolicy policy(2, 8, 0);
  PpoConfig config;
  config.lr = 1e-3;
  config.anneal_lr = true;
  config.minibatches = 1;
  config.epochs = 1;
  config.clip = 0.2;
  Ppo ppo(config, policy->parameters(), 0);
  auto obs = torch::randn({8, 2}), act = torch::randn({8, 1});
  EvaluateFn evaluate = [&](const torch::Tensor& i) {
    return policy->Evaluate(obs.index_select(0, i), act.index_select(0, i));
  };
  AdvantageFn adv = [](const std::vector<float>& v, std::vector<float>* a, std::vector<float>* r) {
    a->assign(v.size(), 1.f);
    *r = v;
  };
  EXPECT_DOUBLE_EQ(ppo.Update(8, evaluate, adv, {0.25}).lr, 0.75e-3);
}

// ppo.measure_snr: the cosine between the policy gradients of two halves of the rollout.
// Every row on one observation, its action a step of c above or below the policy's mean and
// its advantage the step's sign: each row's gradient points the same way (towards moving the
// mean to the rewarded side; the log-std part cancels, the normalised advantages summing to 0),
// so the halves agree exactly. With random actions and advantages they share no direction.
TEST(Ppo, GradientCosineIsOneWhenEveryRowAgreesAndNearZeroForNoise) {
  const int n = 512;
  PpoConfig config;
  config.clip = 0.2;
  config.lr = 1e-3;
  config.minibatches = 4;
  config.epochs = 1;
  config.measure_snr = true;
  auto cosine_with = [&](bool agree) {
    torch::manual_seed(3);
    LowPolicy policy(4, 16, -0.5);
    Ppo ppo(config, policy->parameters(), 11);
    torch::Tensor obs, act;
    std::vector<float> signs(n);
    if (agree) {
      obs = torch::randn({1, 4}).expand({n, 4}).contiguous();
      const float mean = policy->Mean(obs.slice(0, 0, 1)).item<float>();
      std::vector<float> a(n);
      for (int i = 0; i < n; ++i) {
        signs[i] = i % 3 == 0 ? 1.f : -1.f;
        a[i] = mean + 0.4f * signs[i];
      }
      act = torch::tensor(a).reshape({n, 1});
    } else {
      obs = torch::randn({n, 4});
      act = torch::randn({n, 1});
      for (int i = 0; i < n; ++i) signs[i] = torch::randn({1}).item<float>();
    }
    EvaluateFn evaluate = [&](const torch::Tensor& index) {
      return policy->Evaluate(obs.index_select(0, index), act.index_select(0, index));
    };
    AdvantageFn advantages = [&](const std::vector<float>& v, std::vector<float>* a,
                                 std::vector<float>* r) {
      *a = signs;
      *r = v;
    };
    return ppo.Update(n, evaluate, advantages, {0.0}).grad_cosine;
  };
  EXPECT_NEAR(cosine_with(true), 1.0, 1e-4);
  EXPECT_LT(std::abs(cosine_with(false)), 0.3);
}

// Measuring it changes nothing the update does: the same weights after it as without.
TEST(Ppo, MeasuringTheGradientCosineLeavesTheUpdateAsItWas) {
  auto weights_after = [](bool measure) {
    torch::manual_seed(5);
    LowPolicy policy(3, 8, -0.5);
    PpoConfig config;
    config.clip = 0.2;
    config.lr = 1e-2;
    config.minibatches = 2;
    config.epochs = 2;
    config.vf_coef = 0.5;
    config.measure_snr = measure;
    Ppo ppo(config, policy->parameters(), 9);
    auto obs = torch::randn({64, 3}), act = torch::randn({64, 1}), r = torch::randn({64});
    EvaluateFn evaluate = [&](const torch::Tensor& i) {
      return policy->Evaluate(obs.index_select(0, i), act.index_select(0, i));
    };
    AdvantageFn adv = [&](const std::vector<float>& v, std::vector<float>* a,
                          std::vector<float>* ret) {
      a->resize(v.size());
      ret->resize(v.size());
      for (size_t k = 0; k < v.size(); ++k) {
        (*ret)[k] = r[k].item<float>();
        (*a)[k] = (*ret)[k] - v[k];
      }
    };
    PpoStats stats = ppo.Update(64, evaluate, adv, {0.0});
    EXPECT_EQ(std::isnan(stats.grad_cosine), !measure);
    std::vector<torch::Tensor> out;
    for (const auto& p : policy->parameters()) out.push_back(p.detach().clone());
    return out;
  };
  const auto with = weights_after(true), without = weights_after(false);
  ASSERT_EQ(with.size(), without.size());
  for (size_t k = 0; k < with.size(); ++k) EXPECT_TRUE(torch::equal(with[k], without[k])) << k;
}

// A policy and a critic on one shared layer, as the dispatchers' networks are built (their
// encoders feed both heads): a Gaussian policy of one action, its log-std fixed.
struct SharedTrunkImpl : torch::nn::Module {
  SharedTrunkImpl() {
    trunk = register_module("trunk", torch::nn::Linear(3, 8));
    actor = register_module("actor", torch::nn::Linear(8, 1));
    critic = register_module("critic", torch::nn::Linear(8, 1));
  }
  PolicyEval Evaluate(const torch::Tensor& obs, const torch::Tensor& act) {
    auto h = torch::tanh(trunk(obs));
    auto mean = actor(h);
    PolicyEval e;
    e.logp = GaussianLogProb(mean, torch::zeros({1}), act);
    e.entropy = GaussianEntropy(torch::zeros({1}), obs.size(0));
    e.value = critic(h).squeeze(-1);
    return e;
  }
  torch::nn::Linear trunk{nullptr}, actor{nullptr}, critic{nullptr};
};
TORCH_MODULE(SharedTrunk);

// A small PPO problem on SharedTrunk: random observations, actions and returns.
struct SharedTrunkProblem {
  // The seed first, so that the network's initial weights (built next) are the same each time.
  explicit SharedTrunkProblem(int rows) : n((torch::manual_seed(21), rows)) {
    obs = torch::randn({n, 3});
    act = torch::randn({n, 1});
    returns = torch::randn({n}) * 3 + 2;
  }
  EvaluateFn Evaluator() {
    return [this](const torch::Tensor& i) {
      return net->Evaluate(obs.index_select(0, i), act.index_select(0, i));
    };
  }
  AdvantageFn Advantages() {
    return [this](const std::vector<float>& v, std::vector<float>* a, std::vector<float>* r) {
      a->resize(v.size());
      r->resize(v.size());
      for (size_t k = 0; k < v.size(); ++k) {
        (*r)[k] = returns[k].item<float>();
        (*a)[k] = (*r)[k] - v[k];
      }
    };
  }
  torch::Tensor LogProbs() {
    torch::NoGradGuard no_grad;
    return net->Evaluate(obs, act).logp.clone();
  }
  torch::Tensor Values() {
    torch::NoGradGuard no_grad;
    return net->Evaluate(obs, act).value.clone();
  }
  int n;
  SharedTrunk net;
  torch::Tensor obs, act, returns;
};

PpoConfig WarmStartConfig() {
  PpoConfig config;
  config.clip = 0.2;
  config.lr = 1e-2;
  config.minibatches = 2;
  config.epochs = 4;
  config.vf_coef = 0.5;
  return config;
}

// ppo.critic_warmup_updates: the first updates fit the critic's own weights only, so the policy
// (trunk included) is exactly as it started; the update after them moves it.
TEST(Ppo, TheCriticsWarmUpFitsTheCriticAndLeavesThePolicyAsItWas) {
  SharedTrunkProblem p(64);
  PpoConfig config = WarmStartConfig();
  config.critic_warmup_updates = 2;
  Ppo ppo(config, p.net->parameters(), 3);
  const torch::Tensor logp0 = p.LogProbs(), value0 = p.Values();
  const torch::Tensor trunk0 = p.net->trunk->weight.detach().clone();
  double value_loss_first = 0, value_loss_second = 0;
  for (int u = 0; u < 2; ++u) {
    PpoStats s = ppo.Update(p.n, p.Evaluator(), p.Advantages(), {0.0, u});
    EXPECT_TRUE(s.critic_only);
    (u == 0 ? value_loss_first : value_loss_second) = s.value_loss;
  }
  EXPECT_TRUE(torch::equal(p.LogProbs(), logp0));
  EXPECT_TRUE(torch::equal(p.net->trunk->weight, trunk0));
  EXPECT_GT((p.Values() - value0).abs().max().item<double>(), 1e-3);
  EXPECT_LT(value_loss_second, value_loss_first);  // the critic is being fitted
  PpoStats s = ppo.Update(p.n, p.Evaluator(), p.Advantages(), {0.0, 2});
  EXPECT_FALSE(s.critic_only);
  EXPECT_GT((p.LogProbs() - logp0).abs().max().item<double>(), 1e-4);
}

// ppo.lr_warmup_updates ramps the rate linearly from the first update that moves the policy:
// with 2 critic updates and a warm-up of 4, updates 2..5 run at 1/4, 2/4, 3/4 and 4/4 of lr.
TEST(Ppo, TheLearningRateWarmsUpAfterTheCriticsWarmUp) {
  SharedTrunkProblem p(8);
  PpoConfig config = WarmStartConfig();
  config.lr = 1e-3;
  config.critic_warmup_updates = 2;
  config.lr_warmup_updates = 4;
  Ppo ppo(config, p.net->parameters(), 0);
  const double expected[] = {1e-3, 1e-3, 0.25e-3, 0.5e-3, 0.75e-3, 1e-3, 1e-3};
  for (int u = 0; u < 7; ++u) EXPECT_DOUBLE_EQ(ppo.LearningRate({0.0, u}), expected[u]) << u;
  config.anneal_lr = true;  // both: the annealed rate, warmed up
  Ppo annealed(config, p.net->parameters(), 0);
  EXPECT_DOUBLE_EQ(annealed.LearningRate({0.5, 3}), 0.5e-3 * 0.5);
}

// ppo.target_kl stops an update once an epoch's mean approx-KL exceeds it: a bound no epoch
// stays under runs one epoch; none (0) runs them all.
TEST(Ppo, TargetKlStopsTheEpochsOnceThePolicyHasMovedFarEnough) {
  auto epochs_with = [](double target_kl) {
    SharedTrunkProblem p(64);
    PpoConfig config = WarmStartConfig();
    config.epochs = 6;
    config.lr = 5e-2;
    config.target_kl = target_kl;
    Ppo ppo(config, p.net->parameters(), 4);
    PpoStats s = ppo.Update(p.n, p.Evaluator(), p.Advantages(), {0.0, 0});
    EXPECT_EQ(s.gradient_steps, s.epochs_run * 2);
    return s.epochs_run;
  };
  EXPECT_EQ(epochs_with(0), 6);
  EXPECT_EQ(epochs_with(1e-12), 1);
  EXPECT_EQ(epochs_with(1e6), 6);
}

// high.train.kl_to_clone: KL(policy || anchor) is 0 at the anchor, grows as the policy moves,
// and a large weight keeps the policy near the anchor where none lets it drift.
TEST(Ppo, AnAnchorPullsThePolicyBackTowardsIt) {
  auto drift_with = [](double coef, double* kl_first) {
    SharedTrunkProblem p(64);
    PpoConfig config = WarmStartConfig();
    Ppo ppo(config, p.net->parameters(), 5);
    ppo.SetAnchor(coef);
    const torch::Tensor logp0 = p.LogProbs();
    double kl = 0;
    for (int u = 0; u < 8; ++u) {
      PpoStats s = ppo.Update(p.n, p.Evaluator(), p.Advantages(), {0.0, u});
      if (u == 0) *kl_first = s.kl_anchor;
      kl = s.kl_anchor;
    }
    EXPECT_GT(kl, 0);
    return (p.LogProbs() - logp0).abs().mean().item<double>();
  };
  double kl_free = -1, kl_anchored = -1;
  const double free = drift_with(0.0, &kl_free), anchored = drift_with(20.0, &kl_anchored);
  EXPECT_EQ(kl_free, 0.0);  // the first update starts at the anchor
  EXPECT_EQ(kl_anchored, 0.0);
  EXPECT_LT(anchored, 0.5 * free);
}

// The anchor's KL estimate is Schulman's k3 on the rows' actions: for one row whose action is
// 1 nat less likely under the anchor, (e^-1 - 1) + 1 = e^-1.
TEST(Ppo, TheAnchorsKlEstimateIsK3OnTheRowsActions) {
  SharedTrunkProblem p(1);
  PpoConfig config = WarmStartConfig();
  config.minibatches = 1;
  config.epochs = 1;
  config.lr = 0;
  Ppo ppo(config, p.net->parameters(), 6);
  ppo.SetAnchor(1.0);
  // Move the mean by d so that the action's log-probability (-(a - m)^2 / 2 + c) rises by
  // exactly 1 nat.
  double m;
  {
    torch::NoGradGuard no_grad;
    m = p.net->actor(torch::tanh(p.net->trunk(p.obs)))[0][0].item<double>();
  }
  p.act = torch::full({1, 1}, m + 2.0);   // 2 from the mean: logp = -2 + c
  const double d = 2.0 - std::sqrt(2.0);  // then sqrt(2) from it: logp = -1 + c
  {
    torch::NoGradGuard no_grad;
    p.net->actor->bias.add_(d);
  }
  PpoStats s = ppo.Update(1, p.Evaluator(), p.Advantages(), {0.0, 0});
  EXPECT_NEAR(s.kl_anchor, std::exp(-1.0), 1e-4);
}

// ppo.center_advantages = false keeps a sign every row shares: advantages all -1 (every sampled
// action worse than the baseline) lower every row's log-probability; centred, they are all 0
// after the normalisation and the policy gets no gradient at all.
TEST(Ppo, UncentredAdvantagesKeepTheSignEveryRowShares) {
  auto logp_change = [](bool center) {
    SharedTrunkProblem p(64);
    PpoConfig config = WarmStartConfig();
    config.vf_coef = 0;
    config.center_advantages = center;
    Ppo ppo(config, p.net->parameters(), 8);
    const torch::Tensor before = p.LogProbs();
    AdvantageFn minus_one = [](const std::vector<float>& v, std::vector<float>* a,
                               std::vector<float>* r) {
      a->assign(v.size(), -1.f);
      *r = v;
    };
    ppo.Update(p.n, p.Evaluator(), minus_one, {0.0, 0});
    return (p.LogProbs() - before).mean().item<double>();
  };
  EXPECT_EQ(logp_change(true), 0.0);
  EXPECT_LT(logp_change(false), -1e-3);
}

}  // namespace
}  // namespace tsrl
