#pragma once
// Adam (Kingma & Ba, with PyTorch's bias correction and eps) over all parameters at once.
//
// The parameters are rebound as views of one flat buffer, so an update is a handful of tensor
// ops instead of a handful per parameter: on a 2-core CPU libtorch's cost for small networks is
// per-op overhead (docs/running.md §7), and torch::optim::Adam spends most of an update there.
// Global gradient-norm clipping happens on the same flat gradient.

#include <torch/torch.h>

#include <vector>

namespace tsrl {

class FlatAdam {
 public:
  // Rebinds every tensor in `parameters` to a slice of one contiguous buffer (values kept).
  FlatAdam(std::vector<torch::Tensor> parameters, double lr, double eps = 1e-5, double beta1 = 0.9,
           double beta2 = 0.999);

  void ZeroGrad();
  // A copy of the current gradient of every parameter, flat (zeros where there is none).
  torch::Tensor GradientCopy();
  // Clips the global gradient norm to `max_norm` (if > 0) and takes one Adam step. With
  // `keep` (flat, 0/1), the gradient is first multiplied by it: weights where it is 0 stay as
  // they are (their moments see a zero gradient). Returns the gradient norm before clipping.
  double Step(double max_norm, const torch::Tensor& keep = {});
  // A copy of every parameter's current value, flat, and the way back: a parameter whose storage
  // was replaced (Module::load) is read from where it is now, not from the stale buffer.
  torch::Tensor FlatCopy();
  void LoadFlat(const torch::Tensor& weights);
  void set_lr(double lr) { lr_ = lr; }
  double lr() const { return lr_; }

  // State for checkpoints: first and second moments and the step count.
  torch::Tensor& first_moment() { return m_; }
  torch::Tensor& second_moment() { return v_; }
  int64_t steps() const { return t_; }
  void set_steps(int64_t t) { t_ = t; }
  const torch::Tensor& flat() const { return flat_; }

 private:
  // Re-points any parameter whose storage was replaced (e.g. by Module::load) at the flat buffer,
  // keeping its current values.
  void EnsureBound();
  void GatherGradients();

  std::vector<torch::Tensor> params_;
  torch::Tensor flat_, grad_, m_, v_;
  double lr_, eps_, beta1_, beta2_;
  int64_t t_ = 0;
};

}  // namespace tsrl
