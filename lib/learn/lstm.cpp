#include "learn/lstm.h"

#include <vector>

#include "learn/low_policy.h"

namespace tsrl {

LstmNetImpl::LstmNetImpl(int input, int hidden_width) : hidden(hidden_width) {
  ih = register_module("ih", torch::nn::Linear(input, 4 * hidden_width));
  hh = register_module("hh", torch::nn::Linear(hidden_width, 4 * hidden_width));
}

torch::Tensor LstmNetImpl::forward(const torch::Tensor& x) {
  const int64_t rows = x.size(0), steps = x.size(1);
  auto pre = ih(x);  // [R, T, 4H]
  auto h = torch::zeros({rows, hidden}, x.options());
  auto c = torch::zeros({rows, hidden}, x.options());
  std::vector<torch::Tensor> out;
  for (int64_t t = 0; t < steps; ++t) {
    auto gates = (pre.select(1, t) + hh(h)).chunk(4, 1);
    c = torch::sigmoid(gates[1]) * c + torch::sigmoid(gates[0]) * torch::tanh(gates[2]);
    h = torch::sigmoid(gates[3]) * torch::tanh(c);
    out.push_back(h);
  }
  return torch::stack(out, 1);
}

void LstmNetImpl::Export(WeightFile* out, const std::string& prefix) {
  PutLinear(out, prefix + ".ih.0", ih);
  PutLinear(out, prefix + ".hh.0", hh);
}

}  // namespace tsrl
