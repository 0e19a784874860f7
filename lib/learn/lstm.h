#pragma once
// The libtorch twin of core/infer/lstm.h: one LSTM layer (gates i, f, g, o, as torch::nn::LSTM)
// written as two Linear maps, so it exports in the torch-free layout and returns every step's
// hidden state.

#include <torch/torch.h>

#include <string>

namespace tsrl {

class WeightFile;

struct LstmNetImpl : torch::nn::Module {
  LstmNetImpl(int input, int hidden);
  // x [R, T, I] from a zero state -> hidden states [R, T, H].
  torch::Tensor forward(const torch::Tensor& x);
  void Export(WeightFile* out, const std::string& prefix);
  torch::nn::Linear ih{nullptr}, hh{nullptr};
  int hidden;
};
TORCH_MODULE(LstmNet);

}  // namespace tsrl
