#pragma once
// The two action distributions of tsrl, written by hand (libtorch's C++ API has none).

#include <torch/torch.h>

namespace tsrl {

// Diagonal Gaussian with a state-independent log std (broadcast over rows). Actions are the
// unclipped samples; the environment clips what it executes (CleanRL's convention).
torch::Tensor GaussianLogProb(const torch::Tensor& mean, const torch::Tensor& log_std,
                              const torch::Tensor& action);  // [rows], summed over dims
torch::Tensor GaussianEntropy(const torch::Tensor& log_std, int64_t rows);  // [rows]

// Large finite negative for masked logits: -inf gives NaN in softmax when a row is all masked.
inline constexpr double kMaskedLogit = -1e9;

// Categorical over the last dim with invalid entries masked out. Entropy counts valid entries
// only; a row with no valid entry has entropy 0 and uniform (meaningless) probabilities.
class MaskedCategorical {
 public:
  MaskedCategorical(const torch::Tensor& logits, const torch::Tensor& mask);  // mask: bool
  torch::Tensor LogProb(const torch::Tensor& index) const;                    // [rows]
  torch::Tensor Entropy() const;                                              // [rows]
  torch::Tensor Probs() const { return log_probs_.exp(); }
  torch::Tensor Argmax() const { return log_probs_.argmax(-1); }
  const torch::Tensor& log_probs() const { return log_probs_; }

 private:
  torch::Tensor mask_, log_probs_;
};

}  // namespace tsrl
