#include "core/infer/lstm.h"

#include <algorithm>
#include <cmath>

#include "core/infer/weights.h"
#include "core/util/error.h"

namespace tsrl {

namespace {
float Sigmoid(float x) { return 1.f / (1.f + std::exp(-x)); }

// One step of the cell for one row: pre and rec are the two gate products (4H each).
void Cell(const float* pre, const float* rec, int n, float* h, float* c) {
  for (int k = 0; k < n; ++k) {
    const float i = Sigmoid(pre[k] + rec[k]);
    const float f = Sigmoid(pre[n + k] + rec[n + k]);
    const float g = std::tanh(pre[2 * n + k] + rec[2 * n + k]);
    const float o = Sigmoid(pre[3 * n + k] + rec[3 * n + k]);
    c[k] = f * c[k] + i * g;
    h[k] = o * std::tanh(c[k]);
  }
}
}  // namespace

Lstm Lstm::FromWeights(const WeightFile& w, const std::string& prefix) {
  Lstm l;
  l.ih_ = Mlp::FromWeights(w, prefix + ".ih", Activation::kNone);
  l.hh_ = Mlp::FromWeights(w, prefix + ".hh", Activation::kNone);
  if (l.ih_.layers().size() != 1 || l.hh_.layers().size() != 1 || l.hh_.out() != 4 * l.hh_.in() ||
      l.ih_.out() != l.hh_.out())
    throw UsageError(prefix + ": not an LSTM layer (expected ih 4H x I and hh 4H x H)");
  return l;
}

void Lstm::Run(const float* x, int steps, float* h_last) {
  const std::vector<float> zero(hidden(), 0.f);
  RunFrom(zero.data(), zero.data(), x, steps, h_last);
}

void Lstm::RunFrom(const float* h0, const float* c0, const float* x, int steps, float* h_last,
                   float* c_last) {
  const int n = hidden();
  h_.assign(h0, h0 + n);
  c_.assign(c0, c0 + n);
  if (steps > 0) {
    const float* pre = ih_.Forward(x, steps);
    pre_.assign(pre, pre + size_t(steps) * 4 * n);
  }
  for (int t = 0; t < steps; ++t) {
    const float* rec = hh_.Forward(h_.data(), 1);
    Cell(&pre_[size_t(t) * 4 * n], rec, n, h_.data(), c_.data());
  }
  std::copy(h_.begin(), h_.end(), h_last);
  if (c_last) std::copy(c_.begin(), c_.end(), c_last);
}

}  // namespace tsrl
