#include "learn/d2sn_net.h"

#include <cmath>

#include "core/infer/d2sn_model.h"
#include "core/infer/weights.h"
#include "learn/attention.h"
#include "learn/distributions.h"
#include "learn/low_policy.h"

namespace tsrl {

namespace {

constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;
constexpr int kFeedForward = 256;

struct D2snNetImpl : torch::nn::Module {
  explicit D2snNetImpl(const D2snInfo& i) : info(i) {
    const int e = info.embed;
    uavs =
        register_module("uavs", SetEncoderNet(kFu + kFg, e, info.heads, kFeedForward, info.layers));
    tasks = register_module("tasks",
                            SetEncoderNet(kFz + kFg, e, info.heads, kFeedForward, info.layers));
    cross_uz = register_module("cross_uz", MultiHeadAttentionNet(e, e, e, info.heads));
    cross_zu = register_module("cross_zu", MultiHeadAttentionNet(e, e, e, info.heads));
    cross_u_norm =
        register_module("cross_u_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({e})));
    cross_z_norm =
        register_module("cross_z_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({e})));
    pair_q = register_module("pair_q", torch::nn::Linear(e, e));
    pair_k = register_module("pair_k", torch::nn::Linear(e, e));
    hold0 = register_module("hold0", torch::nn::Linear(2 * e + kFg, e));
    hold1 = register_module("hold1", torch::nn::Linear(e, 1));
    critic0 = register_module("critic0", torch::nn::Linear(2 * e + kFg, e));
    critic1 = register_module("critic1", torch::nn::Linear(e, 1));
    pair_cost_weight = register_parameter("pair_cost_weight", torch::full({1}, -1.0));
    for (auto* l : {&pair_q, &pair_k}) OrthogonalInit(*l, 1.0);
    OrthogonalInit(hold0, std::sqrt(2.0));
    OrthogonalInit(critic0, std::sqrt(2.0));
    OrthogonalInit(hold1, 0.01);
    OrthogonalInit(critic1, 1.0);
  }

  // Pair and HOLD logits [B, N * M + 1] (masked) and the pooled state [B, 2E + F_g].
  std::pair<torch::Tensor, torch::Tensor> Forward(const DispatchBatch& b) {
    const int64_t B = b.uav.size(0), N = b.uav.size(1), M = b.task.size(1);
    auto h_u = uavs(b.uav, b.global, torch::Tensor());
    auto h_z = tasks(b.task, b.global, b.task_mask);
    auto u2 = cross_u_norm(h_u + cross_uz(h_u, h_z, b.task_mask));
    auto z2 = cross_z_norm(h_z + cross_zu(h_z, h_u, torch::Tensor()));
    auto scores = torch::matmul(pair_q(u2), pair_k(z2).transpose(1, 2)) /
                  std::sqrt(double(info.embed));                               // [B, N, M]
    auto pairs = 10.0 * torch::tanh(scores + pair_cost_weight * b.pair_cost);  // [B, N, M]
    pairs = pairs.masked_fill(b.pair_mask.narrow(2, 1, M).logical_not(), kMaskedLogit);
    auto pooled = torch::cat({u2.mean(1), MaskedMean(z2, b.task_mask), b.global}, -1);
    auto hold = hold1(torch::relu(hold0(pooled)));  // [B, 1]
    return {torch::cat({pairs.reshape({B, N * M}), hold}, 1), pooled};
  }

  D2snInfo info;
  torch::nn::Linear pair_q{nullptr}, pair_k{nullptr}, hold0{nullptr}, hold1{nullptr},
      critic0{nullptr}, critic1{nullptr};
  SetEncoderNet uavs{nullptr}, tasks{nullptr};
  MultiHeadAttentionNet cross_uz{nullptr}, cross_zu{nullptr};
  torch::nn::LayerNorm cross_u_norm{nullptr}, cross_z_norm{nullptr};
  torch::Tensor pair_cost_weight;
};
TORCH_MODULE(D2snNet);

class D2snLearner : public DispatchLearner {
 public:
  explicit D2snLearner(const D2snInfo& info) : net_(info) {}
  torch::nn::Module& module() override { return *net_; }

  PolicyEval Evaluate(const DispatchBatch& b, const torch::Tensor& uav,
                      const torch::Tensor& key) override {
    const int64_t N = b.uav.size(1), M = b.task.size(1);
    auto [logits, pooled] = net_->Forward(b);
    auto mask = logits.gt(kMaskedLogit / 2);
    MaskedCategorical pick(logits, mask);
    auto index = torch::where(key.gt(0), uav * M + (key - 1), torch::full_like(key, N * M));
    PolicyEval out;
    out.logp = pick.LogProb(index);
    out.entropy = pick.Entropy();
    out.value = Value(pooled);
    return out;
  }
  torch::Tensor Values(const DispatchBatch& b) override { return Value(net_->Forward(b).second); }

  void ExportWeights(WeightFile* out) override {
    D2snNetImpl& n = *net_;
    n.uavs->Export(out, "uav_in", "uav_layer");
    n.tasks->Export(out, "task_in", "task_layer");
    n.cross_uz->Export(out, "cross_uz");
    n.cross_zu->Export(out, "cross_zu");
    PutLayerNorm(out, "cross_u_norm", n.cross_u_norm);
    PutLayerNorm(out, "cross_z_norm", n.cross_z_norm);
    PutLinear(out, "pair_q.0", n.pair_q);
    PutLinear(out, "pair_k.0", n.pair_k);
    PutLinear(out, "hold.0", n.hold0);
    PutLinear(out, "hold.1", n.hold1);
    PutVector(out, "pair_cost_weight", n.pair_cost_weight);
  }
  std::map<std::string, int> Architecture() const override {
    return {
        {"embed", net_->info.embed}, {"heads", net_->info.heads}, {"layers", net_->info.layers}};
  }

 private:
  torch::Tensor Value(const torch::Tensor& pooled) {
    return net_->critic1(torch::relu(net_->critic0(pooled))).squeeze(-1);
  }
  D2snNet net_;
};

}  // namespace

std::unique_ptr<DispatchLearner> MakeD2snLearner(const Config&) {
  return std::make_unique<D2snLearner>(D2snInfo{});
}

}  // namespace tsrl
