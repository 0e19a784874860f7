#include "learn/smore_net.h"

#include <cmath>

#include "core/infer/smore_model.h"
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

// SMORE's prior (SmoreLogPrior) on a batch: gain, cost, valid [B, M] -> log prior [B, M].
torch::Tensor LogPrior(const torch::Tensor& gain, const torch::Tensor& cost,
                       const torch::Tensor& valid) {
  auto score = (gain.clamp_min(0) / (cost.clamp_min(0) + 1e-3)).clamp_max(5.0);
  auto lo = score.masked_fill(valid.logical_not(), 1e30).amin(1, true);
  auto hi = score.masked_fill(valid.logical_not(), -1e30).amax(1, true);
  auto spread = hi - lo;
  auto s =
      torch::where(spread < 1e-5, torch::ones_like(score), (score - lo) / spread.clamp_min(1e-5));
  return torch::where(valid, -0.5 / (1e-3 + s * s), torch::zeros_like(s));
}

struct SmoreNetImpl : torch::nn::Module {
  explicit SmoreNetImpl(const SmoreInfo& i) : info(i) {
    const int e = info.embed;
    uavs =
        register_module("uavs", SetEncoderNet(kFu + kFg, e, info.heads, kFeedForward, info.layers));
    tasks = register_module("tasks",
                            SetEncoderNet(kFz + kFg, e, info.heads, kFeedForward, info.layers));
    context = register_module("context", torch::nn::Linear(e, e));
    up_attn = register_module("up_attn", MultiHeadAttentionNet(e + kFg, e, e, info.heads));
    up_key = register_module("up_key", torch::nn::Linear(e, e));
    low_attn = register_module("low_attn", MultiHeadAttentionNet(3 * e, e + 2, e, info.heads));
    low_key = register_module("low_key", torch::nn::Linear(e + 2, e));
    critic0 = register_module("critic0", torch::nn::Linear(2 * e + kFg, e));
    critic1 = register_module("critic1", torch::nn::Linear(e, 1));
    for (auto* l : {&context, &up_key, &low_key}) OrthogonalInit(*l, 1.0);
    OrthogonalInit(critic0, std::sqrt(2.0));
    OrthogonalInit(critic1, 1.0);
  }

  struct Encoded {
    torch::Tensor h_u, h_z, zbar, c;
  };
  Encoded Encode(const DispatchBatch& b) {
    auto h_z = tasks(b.task, b.global, b.task_mask);
    auto h_u = uavs(b.uav, b.global, torch::Tensor());
    return {h_u, h_z, MaskedMean(h_z, b.task_mask), context(h_u).mean(1)};
  }

  SmoreInfo info;
  torch::nn::Linear context{nullptr}, up_key{nullptr}, low_key{nullptr}, critic0{nullptr},
      critic1{nullptr};
  SetEncoderNet uavs{nullptr}, tasks{nullptr};
  MultiHeadAttentionNet up_attn{nullptr}, low_attn{nullptr};
};
TORCH_MODULE(SmoreNet);

class SmoreLearner : public DispatchLearner {
 public:
  explicit SmoreLearner(const SmoreInfo& info) : net_(info) {}
  torch::nn::Module& module() override { return *net_; }

  PolicyEval Evaluate(const DispatchBatch& b, const torch::Tensor& uav,
                      const torch::Tensor& key) override {
    const int64_t B = b.uav.size(0), M = b.task.size(1);
    const double scale = 1.0 / std::sqrt(double(net_->info.embed));
    auto x = net_->Encode(b);
    auto rows = torch::arange(B, torch::kInt64);
    // UAV pointer.
    auto q_up = torch::cat({x.c, b.global}, -1).unsqueeze(1);                // [B, 1, E + F_g]
    auto glimpse = net_->up_attn(q_up, x.h_u, b.uav_mask);                   // [B, 1, E]
    auto k_up = net_->up_key(x.h_u);                                         // [B, N, E]
    auto uav_logits = 10.0 * torch::tanh((k_up * glimpse).sum(-1) * scale);  // [B, N]
    MaskedCategorical pu(uav_logits, b.uav_mask);
    // Task pointer for the taken UAV.
    auto hw = x.h_u.index({rows, uav});          // [B, E]
    auto cost = b.pair_cost.index({rows, uav});  // [B, M]
    auto kv = torch::cat({x.h_z, cost.unsqueeze(-1), b.raw_gain.unsqueeze(-1)}, -1);
    auto valid = b.pair_mask.index({rows, uav}).narrow(1, 1, M);  // [B, M]
    auto q_low = torch::cat({x.zbar, hw, x.c}, -1).unsqueeze(1);  // [B, 1, 3E]
    auto g_low = net_->low_attn(q_low, kv, valid);                // [B, 1, E]
    auto task_logits = 10.0 * torch::tanh((net_->low_key(kv) * g_low).sum(-1) * scale) +
                       LogPrior(b.raw_gain, cost, valid);
    MaskedCategorical pz(task_logits, valid);
    auto task_logp = torch::where(key.gt(0), pz.LogProb((key - 1).clamp_min(0)), torch::zeros({B}));
    PolicyEval out;
    out.logp = pu.LogProb(uav) + task_logp;
    out.entropy = pu.Entropy() + pz.Entropy();
    out.value = Value(x, b);
    return out;
  }
  torch::Tensor Values(const DispatchBatch& b) override { return Value(net_->Encode(b), b); }

  void ExportWeights(WeightFile* out) override {
    SmoreNetImpl& n = *net_;
    n.uavs->Export(out, "uav_in", "uav_layer");
    n.tasks->Export(out, "task_in", "task_layer");
    PutLinear(out, "context.0", n.context);
    n.up_attn->Export(out, "up_attn");
    PutLinear(out, "up_key.0", n.up_key);
    n.low_attn->Export(out, "low_attn");
    PutLinear(out, "low_key.0", n.low_key);
  }
  std::map<std::string, int> Architecture() const override {
    return {
        {"embed", net_->info.embed}, {"heads", net_->info.heads}, {"layers", net_->info.layers}};
  }

 private:
  torch::Tensor Value(const SmoreNetImpl::Encoded& x, const DispatchBatch& b) {
    return net_->critic1(torch::relu(net_->critic0(torch::cat({x.c, x.zbar, b.global}, -1))))
        .squeeze(-1);
  }
  SmoreNet net_;
};

}  // namespace

std::unique_ptr<DispatchLearner> MakeSmoreLearner(const Config&) {
  return std::make_unique<SmoreLearner>(SmoreInfo{});
}

}  // namespace tsrl
