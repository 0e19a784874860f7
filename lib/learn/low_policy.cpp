#include "learn/low_policy.h"

#include <cmath>

#include "core/infer/normalizer.h"
#include "learn/distributions.h"

namespace tsrl {

LowPolicyImpl::LowPolicyImpl(int features, int hidden, double init_log_std) {
  a0 = register_module("a0", torch::nn::Linear(features, hidden));
  a1 = register_module("a1", torch::nn::Linear(hidden, hidden));
  a2 = register_module("a2", torch::nn::Linear(hidden, 1));
  c0 = register_module("c0", torch::nn::Linear(features, hidden));
  c1 = register_module("c1", torch::nn::Linear(hidden, hidden));
  c2 = register_module("c2", torch::nn::Linear(hidden, 1));
  log_std = register_parameter("log_std", torch::full({1}, init_log_std));
  const double root2 = std::sqrt(2.0);
  OrthogonalInit(a0, root2);
  OrthogonalInit(a1, root2);
  OrthogonalInit(a2, 0.01);
  OrthogonalInit(c0, root2);
  OrthogonalInit(c1, root2);
  OrthogonalInit(c2, 1.0);
}

torch::Tensor LowPolicyImpl::Mean(const torch::Tensor& obs) {
  return a2(torch::relu(a1(torch::relu(a0(obs)))));
}

torch::Tensor LowPolicyImpl::Value(const torch::Tensor& obs) {
  return c2(torch::relu(c1(torch::relu(c0(obs))))).squeeze(-1);
}

PolicyEval LowPolicyImpl::Evaluate(const torch::Tensor& obs, const torch::Tensor& actions) {
  auto mean = Mean(obs);
  return {GaussianLogProb(mean, log_std, actions),
          GaussianEntropy(log_std, obs.size(0)),
          Value(obs),
          {}};
}

void PutLinear(WeightFile* out, const std::string& name, const torch::nn::Linear& layer) {
  auto w = layer->weight.detach().contiguous().to(torch::kFloat32);
  auto b = layer->bias.detach().contiguous().to(torch::kFloat32);
  out->Put(name + ".weight", {w.size(0), w.size(1)},
           std::vector<float>(w.data_ptr<float>(), w.data_ptr<float>() + w.numel()));
  out->Put(name + ".bias", {b.size(0)},
           std::vector<float>(b.data_ptr<float>(), b.data_ptr<float>() + b.numel()));
}

void ExportLowPolicy(LowPolicy& p, const RunningMeanStd& norm, WeightFile* out) {
  PutLinear(out, "actor.0", p->a0);
  PutLinear(out, "actor.1", p->a1);
  PutLinear(out, "actor.2", p->a2);
  PutLinear(out, "critic.0", p->c0);
  PutLinear(out, "critic.1", p->c1);
  PutLinear(out, "critic.2", p->c2);
  out->Put("log_std", {1}, {p->log_std.detach().item<float>()});
  const int d = norm.dims();
  std::vector<float> mean(d), var(d);
  for (int k = 0; k < d; ++k) {
    mean[k] = static_cast<float>(norm.mean()[k]);
    var[k] = static_cast<float>(norm.var()[k]);
  }
  out->Put("obs_mean", {d}, mean);
  out->Put("obs_var", {d}, var);
  out->Put("obs_count", {1}, {static_cast<float>(norm.count())});
}

}  // namespace tsrl
