#include "learn/tsrl_net.h"

#include <cmath>

#include "core/infer/normalizer.h"
#include "core/sim/observation.h"
#include "learn/distributions.h"
#include "learn/low_policy.h"

namespace tsrl {

namespace {

constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;

torch::Tensor MaskedFill(const torch::Tensor& x, const torch::Tensor& mask) {
  return x.masked_fill(mask.logical_not(), kMaskedLogit);
}

}  // namespace

TsrlNetImpl::TsrlNetImpl(const TsrlModelInfo& i) : info(i) {
  const int e = info.embed, h = info.hidden, hh = info.head_hidden;
  uav_enc0 = register_module("uav_enc0", torch::nn::Linear(kFu + kFg, h));
  uav_enc1 = register_module("uav_enc1", torch::nn::Linear(h, e));
  task_enc0 = register_module("task_enc0", torch::nn::Linear(kFz + kFg, h));
  task_enc1 = register_module("task_enc1", torch::nn::Linear(h, e));
  attn_q = register_module("attn_q", torch::nn::Linear(e, e));
  attn_k = register_module("attn_k", torch::nn::Linear(e, e));
  attn_v = register_module("attn_v", torch::nn::Linear(e, e));
  attn_o = register_module("attn_o", torch::nn::Linear(e, e));
  fuse = register_module("fuse", torch::nn::Linear(2 * e, e));
  uav_head0 = register_module("uav_head0", torch::nn::Linear(2 * e + kFg + 2, hh));
  uav_head1 = register_module("uav_head1", torch::nn::Linear(hh, 1));
  task_head0 = register_module("task_head0", torch::nn::Linear(3 * e + 1, hh));
  task_head1 = register_module("task_head1", torch::nn::Linear(hh, 1));
  critic0 = register_module("critic0", torch::nn::Linear(2 * e + kFg, hh));
  critic1 = register_module("critic1", torch::nn::Linear(hh, 1));
  null_key = register_parameter("null_key", torch::randn({e}) * 0.1);
  attn_cost = register_parameter("attn_cost", torch::full({info.heads}, -1.0));
  const double root2 = std::sqrt(2.0);
  for (auto* l : {&uav_enc0, &task_enc0, &uav_head0, &task_head0, &critic0})
    OrthogonalInit(*l, root2);
  for (auto* l : {&uav_enc1, &task_enc1, &attn_q, &attn_k, &attn_v, &attn_o, &fuse})
    OrthogonalInit(*l, 1.0);
  OrthogonalInit(uav_head1, 0.01);
  OrthogonalInit(task_head1, 0.01);
  OrthogonalInit(critic1, 1.0);
}

std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> TsrlNetImpl::Encode(
    const DispatchBatch& b) {
  const int64_t B = b.uav.size(0), N = b.uav.size(1), M = b.task.size(1);
  const int e = info.embed, heads = info.heads, dh = e / heads;
  auto g_u = b.global.unsqueeze(1).expand({B, N, kFg});
  auto g_z = b.global.unsqueeze(1).expand({B, M, kFg});
  auto h_u = uav_enc1(torch::relu(uav_enc0(torch::cat({b.uav, g_u}, -1))));      // [B, N, E]
  auto h_z = task_enc1(torch::relu(task_enc0(torch::cat({b.task, g_z}, -1))));   // [B, M, E]
  auto keys = torch::cat({null_key.view({1, 1, e}).expand({B, 1, e}), h_z}, 1);  // [B, M+1, E]

  auto q = attn_q(h_u).view({B, N, heads, dh}).transpose(1, 2);       // [B, H, N, dh]
  auto k = attn_k(keys).view({B, M + 1, heads, dh}).transpose(1, 2);  // [B, H, M+1, dh]
  auto v = attn_v(keys).view({B, M + 1, heads, dh}).transpose(1, 2);
  auto scores = torch::matmul(q, k.transpose(-1, -2)) / std::sqrt(double(dh));  // [B, H, N, M+1]
  // The insertion cost of each pair biases its attention score (a learned weight per head).
  auto cost = torch::cat({torch::zeros({B, N, 1}), b.pair_cost}, 2);  // [B, N, M+1]
  scores = scores + attn_cost.view({1, heads, 1, 1}) * cost.unsqueeze(1);
  scores = MaskedFill(scores, b.pair_mask.unsqueeze(1));
  auto attn = torch::softmax(scores, -1);
  auto ctx = torch::matmul(attn, v).transpose(1, 2).reshape({B, N, e});
  auto f_u = torch::relu(fuse(torch::cat({h_u, attn_o(ctx)}, -1)));  // [B, N, E]

  auto tm = b.task_mask.to(torch::kFloat32).unsqueeze(-1);  // [B, M, 1]
  auto count = tm.sum(1).clamp_min(1.0);                    // [B, 1]
  auto p_z = (h_z * tm).sum(1) / count;                     // [B, E]
  return {f_u, keys, p_z};
}

torch::Tensor TsrlNetImpl::TaskLogits(const DispatchBatch& b, const torch::Tensor& f_u,
                                      const torch::Tensor& keys, const torch::Tensor& p_z,
                                      const torch::Tensor& uav) {
  const int64_t B = b.uav.size(0), M = b.task.size(1);
  const int e = info.embed;
  auto rows = torch::arange(B, torch::kInt64);
  auto f = f_u.index({rows, uav});                                   // [B, E]
  auto cost = b.pair_cost.index({rows, uav});                        // [B, M]
  cost = torch::cat({torch::zeros({B, 1}), cost}, 1).unsqueeze(-1);  // [B, M+1, 1]
  auto in = torch::cat(
      {f.unsqueeze(1).expand({B, M + 1, e}), keys, p_z.unsqueeze(1).expand({B, M + 1, e}), cost},
      -1);
  auto logits = task_head1(torch::relu(task_head0(in))).squeeze(-1);  // [B, M+1]
  return MaskedFill(logits, b.pair_mask.index({rows, uav}));
}

torch::Tensor TsrlNetImpl::Value(const DispatchBatch& b, const torch::Tensor& f_u,
                                 const torch::Tensor& p_z) {
  auto in = torch::cat({f_u.mean(1), p_z, b.global}, -1);
  return critic1(torch::relu(critic0(in))).squeeze(-1);
}

PolicyEval TsrlNetImpl::Evaluate(const DispatchBatch& b, const torch::Tensor& uav,
                                 const torch::Tensor& key) {
  auto [f_u, keys, p_z] = Encode(b);
  const int64_t B = b.uav.size(0), N = b.uav.size(1), M = b.task.size(1);
  const int e = info.embed;
  PolicyEval out;
  out.value = Value(b, f_u, p_z);
  if (info.variant == TsrlVariant::kSingleStage) {
    // Every (UAV, key) pair through the task head, one softmax over all of them.
    auto cost =
        torch::cat({torch::zeros({B, N, 1}), b.pair_cost}, 2).unsqueeze(-1);  // [B, N, M+1, 1]
    auto in = torch::cat(
        {f_u.unsqueeze(2).expand({B, N, M + 1, e}), keys.unsqueeze(1).expand({B, N, M + 1, e}),
         p_z.view({B, 1, 1, e}).expand({B, N, M + 1, e}), cost},
        -1);
    auto logits = task_head1(torch::relu(task_head0(in))).squeeze(-1).reshape({B, N * (M + 1)});
    MaskedCategorical pair(logits, b.pair_mask.reshape({B, N * (M + 1)}));
    out.logp = pair.LogProb(uav * (M + 1) + key);
    out.entropy = pair.Entropy();
    return out;
  }
  auto in = torch::cat({f_u, p_z.unsqueeze(1).expand({B, N, e}),
                        b.global.unsqueeze(1).expand({B, N, kFg}), UavTaskSummary(b)},
                       -1);
  auto uav_logits = uav_head1(torch::relu(uav_head0(in))).squeeze(-1);  // [B, N]
  MaskedCategorical pu(uav_logits, b.uav_mask);
  MaskedCategorical pz(TaskLogits(b, f_u, keys, p_z, uav),
                       b.pair_mask.index({torch::arange(B, torch::kInt64), uav}));
  out.logp = pu.LogProb(uav) + pz.LogProb(key);
  out.entropy = pu.Entropy() + pz.Entropy();
  return out;
}

torch::Tensor TsrlNetImpl::Values(const DispatchBatch& b) {
  auto [f_u, keys, p_z] = Encode(b);
  return Value(b, f_u, p_z);
}

void ExportTsrlNetWeights(TsrlNet& net, WeightFile* out) {
  PutLinear(out, "uav_enc.0", net->uav_enc0);
  PutLinear(out, "uav_enc.1", net->uav_enc1);
  PutLinear(out, "task_enc.0", net->task_enc0);
  PutLinear(out, "task_enc.1", net->task_enc1);
  PutLinear(out, "attn_q.0", net->attn_q);
  PutLinear(out, "attn_k.0", net->attn_k);
  PutLinear(out, "attn_v.0", net->attn_v);
  PutLinear(out, "attn_o.0", net->attn_o);
  PutLinear(out, "fuse.0", net->fuse);
  PutLinear(out, "uav_head.0", net->uav_head0);
  PutLinear(out, "uav_head.1", net->uav_head1);
  PutLinear(out, "task_head.0", net->task_head0);
  PutLinear(out, "task_head.1", net->task_head1);
  PutLinear(out, "critic.0", net->critic0);
  PutLinear(out, "critic.1", net->critic1);
  auto ac = net->attn_cost.detach().contiguous();
  out->Put("attn_cost", {ac.size(0)},
           std::vector<float>(ac.data_ptr<float>(), ac.data_ptr<float>() + ac.numel()));
  auto nk = net->null_key.detach().contiguous();
  out->Put("null_key", {nk.size(0)},
           std::vector<float>(nk.data_ptr<float>(), nk.data_ptr<float>() + nk.numel()));
}

void ExportTsrlNet(TsrlNet& net, const RunningMeanStd& nu, const RunningMeanStd& nz,
                   const RunningMeanStd& ng, WeightFile* out) {
  ExportTsrlNetWeights(net, out);
  ExportNormalizers(nu, nz, ng, out);
}

namespace {

class TsrlLearner : public DispatchLearner {
 public:
  explicit TsrlLearner(const TsrlModelInfo& info) : net_(info) {}
  torch::nn::Module& module() override { return *net_; }
  PolicyEval Evaluate(const DispatchBatch& b, const torch::Tensor& uav,
                      const torch::Tensor& key) override {
    return net_->Evaluate(b, uav, key);
  }
  torch::Tensor Values(const DispatchBatch& b) override { return net_->Values(b); }
  void ExportWeights(WeightFile* out) override { ExportTsrlNetWeights(net_, out); }
  std::map<std::string, int> Architecture() const override {
    const TsrlModelInfo& i = net_->info;
    return {{"embed", i.embed},
            {"hidden", i.hidden},
            {"head_hidden", i.head_hidden},
            {"heads", i.heads}};
  }

 private:
  TsrlNet net_;
};

}  // namespace

std::unique_ptr<DispatchLearner> MakeTsrlLearner(const Config& c, TsrlVariant variant) {
  TsrlModelInfo info;
  info.variant = variant;
  info.embed = c.high.embed;
  info.hidden = c.high.hidden;
  info.head_hidden = c.high.head_hidden;
  info.heads = c.high.heads;
  return std::make_unique<TsrlLearner>(info);
}

}  // namespace tsrl
