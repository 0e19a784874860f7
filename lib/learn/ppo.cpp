#include "learn/ppo.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/util/error.h"
#include "learn/training_log.h"

namespace tsrl {

void OrthogonalInit(torch::nn::Linear& layer, double gain) {
  torch::NoGradGuard no_grad;
  torch::nn::init::orthogonal_(layer->weight, gain);
  torch::nn::init::zeros_(layer->bias);
}

Ppo::Ppo(const PpoConfig& config, std::vector<torch::Tensor> parameters, uint64_t seed)
    : config_(config),
      parameters_(parameters),
      optimizer_(parameters, config.lr, 1e-5),
      rng_(DeriveSeed(seed, {HashString("ppo-shuffle")})) {}

std::vector<std::vector<int64_t>> Ppo::Minibatches(int n) {
  std::vector<int64_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  for (int i = n - 1; i > 0; --i) std::swap(perm[i], perm[rng_.UniformInt(i + 1)]);
  const int count = std::max(1, std::min(config_.minibatches, n));
  std::vector<std::vector<int64_t>> out(count);
  for (int k = 0; k < count; ++k) {
    int begin = static_cast<int>(int64_t(n) * k / count),
        end = static_cast<int>(int64_t(n) * (k + 1) / count);
    out[k].assign(perm.begin() + begin, perm.begin() + end);
  }
  return out;
}

torch::Tensor Ppo::PolicyGradient(const torch::Tensor& index, const EvaluateFn& evaluate,
                                  const torch::Tensor& adv_all, const torch::Tensor& old_logp_all) {
  PolicyEval e = evaluate(index);
  auto adv = adv_all.index_select(0, index);
  if (adv.size(0) > 1) adv = (adv - adv.mean()) / (adv.std() + 1e-8);
  auto ratio = (e.logp - old_logp_all.index_select(0, index)).exp();
  auto pg_loss =
      torch::max(-adv * ratio, -adv * torch::clamp(ratio, 1 - config_.clip, 1 + config_.clip))
          .mean();
  optimizer_.ZeroGrad();
  pg_loss.backward();
  torch::Tensor gradient = optimizer_.GradientCopy();
  optimizer_.ZeroGrad();
  return gradient;
}

void Ppo::Mark(std::string_view part) {
  if (clock_) clock_->Mark(part);
}

PpoStats Ppo::Update(int n, const EvaluateFn& evaluate, const AdvantageFn& advantages_fn,
                     double progress) {
  PpoStats stats;
  if (n <= 0) return stats;
  const double lr = config_.anneal_lr ? config_.lr * std::max(0.0, 1.0 - progress) : config_.lr;
  optimizer_.set_lr(lr);
  stats.lr = lr;

  // Old log-probs and values with the current weights, in the first epoch's minibatches.
  auto first_epoch = Minibatches(n);
  std::vector<float> old_logp(n), old_values(n);
  {
    torch::NoGradGuard no_grad;
    for (const auto& mb : first_epoch) {
      auto index = torch::tensor(mb, torch::kInt64);
      PolicyEval e = evaluate(index);
      auto lp = e.logp.contiguous(), v = e.value.contiguous();
      const float* lp_data = lp.data_ptr<float>();
      const float* v_data = v.data_ptr<float>();
      for (size_t k = 0; k < mb.size(); ++k) {
        old_logp[mb[k]] = lp_data[k];
        old_values[mb[k]] = v_data[k];
      }
    }
  }
  Mark("update: old values");
  std::vector<float> adv, ret;
  advantages_fn(old_values, &adv, &ret);
  Mark("update: advantages");
  auto adv_all = torch::tensor(adv), ret_all = torch::tensor(ret);
  auto old_logp_all = torch::tensor(old_logp), old_v_all = torch::tensor(old_values);
  auto mean_std = [&](const torch::Tensor& t, double* mean, double* std) {
    *mean = t.mean().item<double>();
    *std = t.numel() > 1 ? t.std().item<double>() : 0;
  };
  mean_std(adv_all, &stats.adv_mean, &stats.adv_std);
  mean_std(ret_all, &stats.return_mean, &stats.return_std);
  mean_std(old_v_all, &stats.value_mean, &stats.value_std);
  if (config_.measure_snr && n >= 4) {
    // Two random halves of the rollout (the first epoch's order), each's own gradient at the
    // update's start.
    std::vector<int64_t> order;
    for (const auto& mb : first_epoch) order.insert(order.end(), mb.begin(), mb.end());
    const size_t half = order.size() / 2;
    const std::vector<int64_t> a(order.begin(), order.begin() + half);
    const std::vector<int64_t> b(order.begin() + half, order.end());
    const torch::Tensor ga =
        PolicyGradient(torch::tensor(a, torch::kInt64), evaluate, adv_all, old_logp_all);
    const torch::Tensor gb =
        PolicyGradient(torch::tensor(b, torch::kInt64), evaluate, adv_all, old_logp_all);
    const double norms = ga.norm().item<double>() * gb.norm().item<double>();
    stats.grad_cosine = norms > 0 ? (ga * gb).sum().item<double>() / norms : 0;
    Mark("update: gradient cosine");
  }
  double sum_norm = 0;

  double sum_pg = 0, sum_v = 0, sum_ent = 0, sum_kl = 0, sum_clip = 0;
  int steps = 0;
  for (int epoch = 0; epoch < config_.epochs; ++epoch) {
    auto batches = epoch == 0 ? first_epoch : Minibatches(n);
    for (size_t b = 0; b < batches.size(); ++b) {
      auto index = torch::tensor(batches[b], torch::kInt64);
      PolicyEval e = evaluate(index);
      auto mb_adv = adv_all.index_select(0, index);
      if (mb_adv.size(0) > 1) mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8);
      auto log_ratio = e.logp - old_logp_all.index_select(0, index);
      auto ratio = log_ratio.exp();
      if (epoch == 0 && b == 0)
        stats.first_ratio_max_deviation = (ratio - 1).abs().max().item<double>();
      auto pg1 = -mb_adv * ratio;
      auto pg2 = -mb_adv * torch::clamp(ratio, 1 - config_.clip, 1 + config_.clip);
      auto pg_loss = torch::max(pg1, pg2).mean();
      auto mb_ret = ret_all.index_select(0, index);
      torch::Tensor v_loss;
      if (config_.clip_value) {
        auto old_v = old_v_all.index_select(0, index);
        auto v_clipped = old_v + torch::clamp(e.value - old_v, -config_.clip, config_.clip);
        v_loss = 0.5 * torch::max((e.value - mb_ret).pow(2), (v_clipped - mb_ret).pow(2)).mean();
      } else {
        v_loss = 0.5 * (e.value - mb_ret).pow(2).mean();
      }
      auto entropy = e.entropy.mean();
      auto loss = pg_loss - config_.ent_coef * entropy + config_.vf_coef * v_loss;
      if (e.aux_loss.defined()) loss = loss + e.aux_loss;
      if (!std::isfinite(loss.item<double>()))
        throw RuntimeError("PPO loss is not finite (epoch " + std::to_string(epoch) +
                           ", minibatch " + std::to_string(b) +
                           "): rewards or observations went non-finite");
      Mark("update: forward");
      optimizer_.ZeroGrad();
      loss.backward();
      Mark("update: backward");
      sum_norm += optimizer_.Step(config_.max_grad_norm);
      Mark("update: optimiser");
      {
        torch::NoGradGuard no_grad;
        // One small tensor and one sync per step for the statistics.
        auto s = torch::stack({pg_loss.detach(), v_loss.detach(), entropy.detach(),
                               ((ratio - 1) - log_ratio).mean().detach(),
                               ((ratio - 1).abs() > config_.clip).to(torch::kFloat32).mean()});
        auto a = s.accessor<float, 1>();
        sum_pg += a[0];
        sum_v += a[1];
        sum_ent += a[2];
        sum_kl += a[3];
        sum_clip += a[4];
      }
      ++steps;
    }
  }
  stats.gradient_steps = steps;
  stats.grad_norm = sum_norm / steps;
  stats.policy_loss = sum_pg / steps;
  stats.value_loss = sum_v / steps;
  stats.entropy = sum_ent / steps;
  stats.approx_kl = sum_kl / steps;
  stats.clipfrac = sum_clip / steps;
  double var_ret = ret_all.var().item<double>();
  stats.explained_var = var_ret > 0 ? 1 - (ret_all - old_v_all).var().item<double>() / var_ret : 0;
  return stats;
}

}  // namespace tsrl
