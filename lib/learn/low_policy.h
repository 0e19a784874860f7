#pragma once
// The Stage I actor-critic (docs/methods.md §11): separate ReLU MLPs (hidden 256) for the mean of a
// Gaussian over the raw action u (mapped to an airspeed fraction by LowActionToFraction) and for
// the value, with a state-independent log std. Orthogonal init: hidden gain sqrt(2), policy head
// 0.01, value head 1. ReLU rather than tanh: the same returns in our runs at ~25 % more
// training transitions per second (libtorch's tanh costs ~36 us per 64 x 256 block here).

#include <torch/torch.h>

#include "core/infer/weights.h"
#include "learn/ppo.h"

namespace tsrl {

class RunningMeanStd;

struct LowPolicyImpl : torch::nn::Module {
  LowPolicyImpl(int features, int hidden, double init_log_std);
  torch::Tensor Mean(const torch::Tensor& obs);   // [rows, 1]
  torch::Tensor Value(const torch::Tensor& obs);  // [rows]
  // Log-prob, entropy and value of the stored raw actions (ppo.h).
  PolicyEval Evaluate(const torch::Tensor& obs, const torch::Tensor& actions);

  torch::nn::Linear a0{nullptr}, a1{nullptr}, a2{nullptr}, c0{nullptr}, c1{nullptr}, c2{nullptr};
  torch::Tensor log_std;
};
TORCH_MODULE(LowPolicy);

// Writes the actor ("actor.k"), critic ("critic.k"), log_std and normaliser into `out`.
void ExportLowPolicy(LowPolicy& policy, const RunningMeanStd& normalizer, WeightFile* out);

// nn.Linear weights and biases as named float tensors, "<prefix>.<k>".
void PutLinear(WeightFile* out, const std::string& name, const torch::nn::Linear& layer);

}  // namespace tsrl
