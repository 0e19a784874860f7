#include "learn/distributions.h"

#include <cmath>

namespace tsrl {

torch::Tensor GaussianLogProb(const torch::Tensor& mean, const torch::Tensor& log_std,
                              const torch::Tensor& action) {
  auto var = (2 * log_std).exp();
  auto lp = -((action - mean).pow(2)) / (2 * var) - log_std - 0.5 * std::log(2 * M_PI);
  return lp.sum(-1);
}

torch::Tensor GaussianEntropy(const torch::Tensor& log_std, int64_t rows) {
  auto per_dim = 0.5 + 0.5 * std::log(2 * M_PI) + log_std;
  return per_dim.sum(-1).expand({rows});
}

MaskedCategorical::MaskedCategorical(const torch::Tensor& logits, const torch::Tensor& mask)
    : mask_(mask) {
  auto masked = logits.masked_fill(mask.logical_not(), kMaskedLogit);
  log_probs_ = torch::log_softmax(masked, -1);
}

torch::Tensor MaskedCategorical::LogProb(const torch::Tensor& index) const {
  return log_probs_.gather(-1, index.unsqueeze(-1)).squeeze(-1);
}

torch::Tensor MaskedCategorical::Entropy() const {
  auto p = log_probs_.exp();
  auto terms = (p * log_probs_).masked_fill(mask_.logical_not(), 0.0);
  return -terms.sum(-1);
}

}  // namespace tsrl
