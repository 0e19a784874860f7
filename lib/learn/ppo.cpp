#include "learn/ppo.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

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
  adv = NormalizeAdvantages(adv);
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

torch::Tensor Ppo::NormalizeAdvantages(const torch::Tensor& adv) const {
  if (adv.size(0) <= 1) return adv;
  if (!config_.center_advantages) return adv / (adv.pow(2).mean().sqrt() + 1e-8);
  return (adv - adv.mean()) / (adv.std() + 1e-8);
}

void Ppo::Mark(std::string_view part) {
  if (clock_) clock_->Mark(part);
}

void Ppo::SetAnchor(double coef) {
  anchor_ = optimizer_.FlatCopy();
  anchor_coef_ = coef;
}

void Ppo::RestoreAnchor(const torch::Tensor& weights, double coef) {
  if (weights.numel() != optimizer_.flat().numel())
    throw std::invalid_argument("Ppo::RestoreAnchor: the anchor does not fit the network");
  anchor_ = weights.clone();
  anchor_coef_ = coef;
}

double Ppo::LearningRate(UpdateSchedule when) const {
  double lr = config_.anneal_lr ? config_.lr * std::max(0.0, 1.0 - when.progress) : config_.lr;
  // The warm-up starts with the first update that moves the policy.
  const int policy_update = when.update - config_.critic_warmup_updates;
  if (config_.lr_warmup_updates > 0 && policy_update >= 0 &&
      policy_update < config_.lr_warmup_updates)
    lr *= double(policy_update + 1) / double(config_.lr_warmup_updates);
  return lr;
}

std::vector<float> Ppo::AnchorLogProbs(const std::vector<std::vector<int64_t>>& batches, int n,
                                       const EvaluateFn& evaluate) {
  torch::NoGradGuard no_grad;
  const torch::Tensor current = optimizer_.FlatCopy();
  optimizer_.LoadFlat(anchor_);
  std::vector<float> out(n);
  try {
    for (const auto& mb : batches) {
      auto lp = evaluate(torch::tensor(mb, torch::kInt64)).logp.contiguous();
      const float* data = lp.data_ptr<float>();
      for (size_t k = 0; k < mb.size(); ++k) out[mb[k]] = data[k];
    }
  } catch (...) {
    optimizer_.LoadFlat(current);
    throw;
  }
  optimizer_.LoadFlat(current);
  return out;
}

torch::Tensor Ppo::CriticOnlyMask(const std::vector<std::vector<int64_t>>& batches,
                                  const EvaluateFn& evaluate) {
  // Over every row, so that a unit idle on some rows is not taken for the critic's.
  optimizer_.ZeroGrad();
  for (const auto& mb : batches) {
    PolicyEval e = evaluate(torch::tensor(mb, torch::kInt64));
    (e.logp.sum() + e.entropy.sum()).backward();
  }
  torch::Tensor moves_policy = optimizer_.GradientCopy().ne(0);
  optimizer_.ZeroGrad();
  return moves_policy.logical_not().to(torch::kFloat32);
}

PpoStats Ppo::Update(int n, const EvaluateFn& evaluate, const AdvantageFn& advantages_fn,
                     UpdateSchedule when, const BehaviourLogProbs* behaviour) {
  PpoStats stats;
  if (n <= 0) return stats;
  const double lr = LearningRate(when);
  optimizer_.set_lr(lr);
  stats.lr = lr;
  stats.critic_only = when.update < config_.critic_warmup_updates;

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
  if (behaviour && !behaviour->empty()) {
    stats.logp_dev = 0;
    for (const auto& [row, logp] : *behaviour) {
      if (row < 0 || row >= n) throw std::logic_error("Ppo::Update: a behaviour row out of range");
      stats.logp_dev = std::max(stats.logp_dev, std::abs(double(old_logp[row]) - double(logp)));
    }
  }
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
  // KL(policy || anchor) = E_policy[(rho - 1) - log rho], rho = anchor / policy (Schulman's
  // k3: never negative, low variance), on the rollout's actions, which the policy drew.
  torch::Tensor anchor_logp_all;
  auto kl_to_anchor = [&](const torch::Tensor& logp, const torch::Tensor& anchor_logp) {
    auto log_rho = torch::clamp(anchor_logp - logp, -20.0, 20.0);
    return (log_rho.exp() - 1) - log_rho;
  };
  if (anchored()) {
    anchor_logp_all = torch::tensor(AnchorLogProbs(first_epoch, n, evaluate));
    stats.kl_anchor = kl_to_anchor(old_logp_all, anchor_logp_all).mean().item<double>();
    Mark("update: anchor");
  }
  if (stats.critic_only && !critic_mask_.defined())
    critic_mask_ = CriticOnlyMask(first_epoch, evaluate);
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
    double epoch_kl = 0;
    for (size_t b = 0; b < batches.size(); ++b) {
      auto index = torch::tensor(batches[b], torch::kInt64);
      PolicyEval e = evaluate(index);
      auto mb_adv = adv_all.index_select(0, index);
      mb_adv = NormalizeAdvantages(mb_adv);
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
      torch::Tensor loss;
      if (stats.critic_only) {
        loss = config_.vf_coef * v_loss;
      } else {
        loss = pg_loss - config_.ent_coef * entropy + config_.vf_coef * v_loss;
        // The rows were drawn by the old policy: the ratio reweights them to the current one.
        if (anchored() && anchor_coef_ > 0)
          loss = loss +
                 anchor_coef_ *
                     (ratio * kl_to_anchor(e.logp, anchor_logp_all.index_select(0, index))).mean();
        if (e.aux_loss.defined()) loss = loss + e.aux_loss;
      }
      if (!std::isfinite(loss.item<double>()))
        throw RuntimeError("PPO loss is not finite (epoch " + std::to_string(epoch) +
                           ", minibatch " + std::to_string(b) +
                           "): rewards or observations went non-finite");
      Mark("update: forward");
      optimizer_.ZeroGrad();
      loss.backward();
      Mark("update: backward");
      sum_norm += optimizer_.Step(config_.max_grad_norm,
                                  stats.critic_only ? critic_mask_ : torch::Tensor());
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
        epoch_kl += a[3];
      }
      ++steps;
    }
    stats.epochs_run = epoch + 1;
    // CleanRL's early stop: the policy has moved as far as one update may.
    if (config_.target_kl > 0 && epoch_kl / double(batches.size()) > config_.target_kl) break;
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
