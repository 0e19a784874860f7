#include "learn/deco_net.h"

#include <fmt/format.h>

#include <cmath>

#include "core/infer/weights.h"
#include "learn/attention.h"
#include "learn/distributions.h"
#include "learn/low_policy.h"

namespace tsrl {

namespace {

constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;
// The original's trunk widths (512 -> 256 -> 128 -> 64, then 32).
constexpr int kTrunk[] = {512, 256, 128, 64, 32};
constexpr int kNormed = 4;  // the first four layers are layer-normalised

// Linear layers k = 0..5 (the last is the head), LayerNorm after the first four, ReLU between.
struct TrunkImpl : torch::nn::Module {
  TrunkImpl(int in, int out, double head_gain) {
    int width = in;
    for (int k = 0; k < 5; ++k) {
      linear.push_back(register_module(fmt::format("l{}", k), torch::nn::Linear(width, kTrunk[k])));
      OrthogonalInit(linear.back(), std::sqrt(2.0));
      if (k < kNormed)
        norm.push_back(register_module(
            fmt::format("n{}", k),
            torch::nn::LayerNorm(torch::nn::LayerNormOptions({kTrunk[k]}).eps(1e-5))));
      width = kTrunk[k];
    }
    linear.push_back(register_module("l5", torch::nn::Linear(width, out)));
    OrthogonalInit(linear.back(), head_gain);
  }
  torch::Tensor forward(torch::Tensor x) {
    for (int k = 0; k < 5; ++k) {
      x = linear[k](x);
      if (k < kNormed) x = norm[k](x);
      x = torch::relu(x);
    }
    return linear[5](x);
  }
  void Export(WeightFile* out, const std::string& prefix) {
    for (int k = 0; k < 6; ++k) {
      const std::string name = prefix + "." + std::to_string(k);
      PutLinear(out, name, linear[k]);
      if (k < kNormed) {
        PutLayerNorm(out, name + ".norm", norm[k]);
      }
    }
  }
  std::vector<torch::nn::Linear> linear;
  std::vector<torch::nn::LayerNorm> norm;
};
TORCH_MODULE(Trunk);

struct DecoNetImpl : torch::nn::Module {
  DecoNetImpl()
      : selector(register_module("selector", Trunk(kFu + kFg + 3, 2, 0.01))),
        scheduler(register_module("scheduler", Trunk(kFu + kFz + kFg + 1, 1, 0.01))),
        critic(register_module("critic", Trunk(kFu + kFz + kFg, 1, 1.0))) {}
  Trunk selector, scheduler, critic;
};
TORCH_MODULE(DecoNet);

class DecoLearner : public DispatchLearner {
 public:
  torch::nn::Module& module() override { return *net_; }

  PolicyEval Evaluate(const DispatchBatch& b, const torch::Tensor& uav,
                      const torch::Tensor& key) override {
    const int64_t B = b.uav.size(0), M = b.task.size(1);
    auto rows = torch::arange(B, torch::kInt64);
    auto u = b.uav.index({rows, uav});                                         // [B, F_u]
    auto summary = UavTaskSummary(b);                                          // [B, N, 2]
    auto cheapest = summary.select(2, 0);                                      // [B, N]
    auto least = cheapest.masked_fill(b.uav_mask.logical_not(), 1.0).amin(1);  // [B]
    auto own = summary.index({rows, uav});                                     // [B, 2]
    auto s = torch::cat({own, (own.select(1, 0) - least).unsqueeze(-1)}, -1);  // [B, 3]
    MaskedCategorical select(net_->selector->forward(torch::cat({u, b.global, s}, -1)),
                             torch::ones({B, 2}, torch::kBool));
    auto cost = b.pair_cost.index({rows, uav}).unsqueeze(-1);  // [B, M, 1]
    auto in = torch::cat({u.unsqueeze(1).expand({B, M, kFu}), b.task,
                          b.global.unsqueeze(1).expand({B, M, kFg}), cost},
                         -1);
    auto task_mask = b.pair_mask.index({rows, uav}).narrow(1, 1, M);  // [B, M]
    MaskedCategorical task(net_->scheduler->forward(in).squeeze(-1), task_mask);
    auto assigned = key.gt(0);
    auto task_index = (key - 1).clamp_min(0);
    PolicyEval out;
    out.logp =
        torch::where(assigned, select.LogProb(torch::ones_like(key)) + task.LogProb(task_index),
                     select.LogProb(torch::zeros_like(key)));
    // The joint entropy of (assign?, task): H(selector) + P(assign) H(scheduler).
    out.entropy = select.Entropy() + select.Probs().select(1, 1) * task.Entropy();
    out.value = Values(b);
    return out;
  }

  torch::Tensor Values(const DispatchBatch& b) override {
    auto tm = b.task_mask.to(torch::kFloat32).unsqueeze(-1);
    auto tasks = (b.task * tm).sum(1) / tm.sum(1).clamp_min(1.0);
    return net_->critic->forward(torch::cat({b.uav.mean(1), tasks, b.global}, -1)).squeeze(-1);
  }

  void ExportWeights(WeightFile* out) override {
    net_->selector->Export(out, "selector");
    net_->scheduler->Export(out, "scheduler");
  }

  std::map<std::string, int> Architecture() const override { return {{"trunk", kTrunk[0]}}; }

 private:
  DecoNet net_;
};

}  // namespace

std::unique_ptr<DispatchLearner> MakeDecoLearner(const Config&) {
  return std::make_unique<DecoLearner>();
}

}  // namespace tsrl
