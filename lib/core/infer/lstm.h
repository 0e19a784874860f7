#pragma once
// A single-layer LSTM for torch-free inference, the twin of torch::nn::LSTM (one layer, gates in
// torch's order i, f, g, o):
//   [i f g o] = x_t W_ih^T + b_ih + h_{t-1} W_hh^T + b_hh
//   c_t = sigmoid(f) c_{t-1} + sigmoid(i) tanh(g),   h_t = sigmoid(o) tanh(c_t)
// from a zero state. Weights "<prefix>.ih.0.weight/bias" (4H x I) and "<prefix>.hh.0.weight/bias"
// (4H x H), as learn/lstm.h exports them.

#include <string>
#include <vector>

#include "core/infer/dense.h"

namespace tsrl {

class WeightFile;

class Lstm {
 public:
  static Lstm FromWeights(const WeightFile& w, const std::string& prefix);
  int input() const { return ih_.in(); }
  int hidden() const { return hh_.in(); }
  // Runs over x[steps x input()] and writes the last hidden state (hidden() floats; zeros when
  // steps == 0) to h_last.
  void Run(const float* x, int steps, float* h_last);
  // The same from state (h0, c0) (hidden() floats each); the last cell state goes to c_last
  // when given.
  void RunFrom(const float* h0, const float* c0, const float* x, int steps, float* h_last,
               float* c_last = nullptr);

 private:
  Mlp ih_, hh_;
  std::vector<float> pre_, h_, c_;
};

}  // namespace tsrl
