#include "learn/attention.h"

#include <cmath>

#include "core/infer/weights.h"
#include "learn/distributions.h"
#include "learn/low_policy.h"
#include "learn/ppo.h"

namespace tsrl {

MultiHeadAttentionNetImpl::MultiHeadAttentionNetImpl(int query_in, int key_in, int embed, int h)
    : heads(h) {
  q = register_module("q", torch::nn::Linear(query_in, embed));
  k = register_module("k", torch::nn::Linear(key_in, embed));
  v = register_module("v", torch::nn::Linear(key_in, embed));
  o = register_module("o", torch::nn::Linear(embed, embed));
  for (auto* l : {&q, &k, &v, &o}) OrthogonalInit(*l, 1.0);
}

torch::Tensor MultiHeadAttentionNetImpl::forward(const torch::Tensor& x, const torch::Tensor& y,
                                                 const torch::Tensor& key_mask) {
  const int64_t B = x.size(0), nq = x.size(1), nk = y.size(1), e = q->options.out_features(),
                dh = e / heads;
  auto qs = q(x).view({B, nq, heads, dh}).transpose(1, 2);  // [B, H, nq, dh]
  auto ks = k(y).view({B, nk, heads, dh}).transpose(1, 2);
  auto vs = v(y).view({B, nk, heads, dh}).transpose(1, 2);
  auto scores = torch::matmul(qs, ks.transpose(-1, -2)) / std::sqrt(double(dh));
  if (key_mask.defined())
    scores = scores.masked_fill(key_mask.view({B, 1, 1, nk}).logical_not(), kMaskedLogit);
  auto ctx = torch::matmul(torch::softmax(scores, -1), vs).transpose(1, 2).reshape({B, nq, e});
  return o(ctx);
}

void MultiHeadAttentionNetImpl::Export(WeightFile* out, const std::string& prefix) {
  PutLinear(out, prefix + ".q.0", q);
  PutLinear(out, prefix + ".k.0", k);
  PutLinear(out, prefix + ".v.0", v);
  PutLinear(out, prefix + ".o.0", o);
}

TransformerLayerNetImpl::TransformerLayerNetImpl(int embed, int heads, int feed_forward) {
  attn = register_module("attn", MultiHeadAttentionNet(embed, embed, embed, heads));
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({embed})));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({embed})));
  ff0 = register_module("ff0", torch::nn::Linear(embed, feed_forward));
  ff1 = register_module("ff1", torch::nn::Linear(feed_forward, embed));
  OrthogonalInit(ff0, std::sqrt(2.0));
  OrthogonalInit(ff1, 1.0);
}

torch::Tensor TransformerLayerNetImpl::forward(const torch::Tensor& x, const torch::Tensor& mask) {
  auto h = norm1(x + attn(x, x, mask));
  return norm2(h + ff1(torch::relu(ff0(h))));
}

void TransformerLayerNetImpl::Export(WeightFile* out, const std::string& prefix) {
  attn->Export(out, prefix + ".attn");
  PutLinear(out, prefix + ".ff.0", ff0);
  PutLinear(out, prefix + ".ff.1", ff1);
  PutLayerNorm(out, prefix + ".norm1", norm1);
  PutLayerNorm(out, prefix + ".norm2", norm2);
}

SetEncoderNetImpl::SetEncoderNetImpl(int features, int embed, int heads, int feed_forward,
                                     int count) {
  in = register_module("input", torch::nn::Linear(features, embed));
  OrthogonalInit(in, 1.0);
  for (int l = 0; l < count; ++l)
    layers.push_back(register_module("layer" + std::to_string(l),
                                     TransformerLayerNet(embed, heads, feed_forward)));
}

torch::Tensor SetEncoderNetImpl::forward(const torch::Tensor& rows, const torch::Tensor& global,
                                         const torch::Tensor& key_mask) {
  const int64_t B = rows.size(0), n = rows.size(1), g = global.size(1);
  auto h = in(torch::cat({rows, global.unsqueeze(1).expand({B, n, g})}, -1));
  for (auto& l : layers) h = l(h, key_mask);
  return h;
}

void SetEncoderNetImpl::Export(WeightFile* out, const std::string& in_name,
                               const std::string& layer_prefix) {
  PutLinear(out, in_name + ".0", in);
  for (size_t l = 0; l < layers.size(); ++l)
    layers[l]->Export(out, layer_prefix + "." + std::to_string(l));
}

torch::Tensor MaskedMean(const torch::Tensor& rows, const torch::Tensor& mask) {
  auto m = mask.to(torch::kFloat32).unsqueeze(-1);
  return (rows * m).sum(1) / m.sum(1).clamp_min(1.0);
}

void PutVector(WeightFile* out, const std::string& name, const torch::Tensor& t) {
  auto c = t.detach().contiguous().to(torch::kFloat32);
  out->Put(name, {c.numel()},
           std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel()));
}

void PutLayerNorm(WeightFile* out, const std::string& name, const torch::nn::LayerNorm& norm) {
  PutVector(out, name + ".weight", norm->weight);
  PutVector(out, name + ".bias", norm->bias);
}

}  // namespace tsrl
