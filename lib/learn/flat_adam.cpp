#include "learn/flat_adam.h"

#include <cmath>

namespace tsrl {

FlatAdam::FlatAdam(std::vector<torch::Tensor> parameters, double lr, double eps, double beta1,
                   double beta2)
    : params_(std::move(parameters)), lr_(lr), eps_(eps), beta1_(beta1), beta2_(beta2) {
  int64_t total = 0;
  for (const auto& p : params_) total += p.numel();
  flat_ = torch::empty({total}, torch::kFloat32);
  grad_ = torch::zeros({total}, torch::kFloat32);
  m_ = torch::zeros({total}, torch::kFloat32);
  v_ = torch::zeros({total}, torch::kFloat32);
  torch::NoGradGuard no_grad;
  int64_t offset = 0;
  for (auto& p : params_) {
    const int64_t n = p.numel();
    auto slice = flat_.narrow(0, offset, n);
    slice.copy_(p.detach().reshape({n}));
    p.set_data(slice.view(p.sizes()));
    // Gradients accumulate straight into the flat gradient buffer.
    p.mutable_grad() = grad_.narrow(0, offset, n).view(p.sizes());
    offset += n;
  }
}

void FlatAdam::EnsureBound() {
  torch::NoGradGuard no_grad;
  int64_t offset = 0;
  for (auto& p : params_) {
    const int64_t n = p.numel();
    auto slice = flat_.narrow(0, offset, n);
    if (p.data_ptr() != slice.data_ptr()) {
      slice.copy_(p.detach().reshape({n}));
      p.set_data(slice.view(p.sizes()));
    }
    offset += n;
  }
}

void FlatAdam::ZeroGrad() {
  EnsureBound();
  grad_.zero_();
  int64_t offset = 0;
  for (auto& p : params_) {
    const int64_t n = p.numel();
    // Autograd may have replaced a gradient tensor instead of accumulating into the view.
    if (!p.grad().defined() || p.grad().data_ptr() != grad_.narrow(0, offset, n).data_ptr())
      p.mutable_grad() = grad_.narrow(0, offset, n).view(p.sizes());
    offset += n;
  }
}

void FlatAdam::GatherGradients() {
  // Gather any gradient autograd put elsewhere (it accumulates in place into defined grads).
  int64_t offset = 0;
  for (auto& p : params_) {
    const int64_t n = p.numel();
    auto slot = grad_.narrow(0, offset, n);
    if (p.grad().defined() && p.grad().data_ptr() != slot.data_ptr())
      slot.copy_(p.grad().reshape({n}));
    offset += n;
  }
}

torch::Tensor FlatAdam::GradientCopy() {
  EnsureBound();
  torch::NoGradGuard no_grad;
  GatherGradients();
  return grad_.clone();
}

torch::Tensor FlatAdam::FlatCopy() {
  EnsureBound();
  return flat_.detach().clone();
}

void FlatAdam::LoadFlat(const torch::Tensor& weights) {
  EnsureBound();
  torch::NoGradGuard no_grad;
  flat_.copy_(weights);
}

double FlatAdam::Step(double max_norm, const torch::Tensor& keep) {
  EnsureBound();
  torch::NoGradGuard no_grad;
  GatherGradients();
  if (keep.defined()) grad_.mul_(keep);
  const double norm = grad_.norm().item<double>();
  if (max_norm > 0 && norm > max_norm) grad_.mul_(max_norm / (norm + 1e-6));
  ++t_;
  m_.mul_(beta1_).add_(grad_, 1 - beta1_);
  v_.mul_(beta2_).addcmul_(grad_, grad_, 1 - beta2_);
  const double bias1 = 1 - std::pow(beta1_, double(t_));
  const double bias2 = 1 - std::pow(beta2_, double(t_));
  auto denom = (v_.sqrt() / std::sqrt(bias2)).add_(eps_);
  flat_.addcdiv_(m_, denom, -lr_ / bias1);
  return norm;
}

}  // namespace tsrl
