#include "core/infer/choice.h"

#include <algorithm>
#include <cmath>

namespace tsrl {

void SoftmaxOf(const float* logits, int n, std::vector<double>* p) {
  p->resize(n);
  float hi = *std::max_element(logits, logits + n);
  double sum = 0;
  for (int k = 0; k < n; ++k) sum += ((*p)[k] = std::exp(double(logits[k]) - hi));
  for (auto& v : *p) v /= sum;
}

int ChooseIndex(const float* logits, int n, bool greedy, Rng* rng) {
  if (greedy) return static_cast<int>(std::max_element(logits, logits + n) - logits);
  std::vector<double> p;
  SoftmaxOf(logits, n, &p);
  double u = rng->Uniform(), acc = 0;
  int last_valid = 0;
  for (int k = 0; k < n; ++k) {
    if (logits[k] <= kMaskedLogitF / 2) continue;
    last_valid = k;
    acc += p[k];
    if (u < acc) return k;
  }
  return last_valid;
}

}  // namespace tsrl
