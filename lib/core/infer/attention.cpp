#include "core/infer/attention.h"

#include <algorithm>
#include <cmath>

#include "core/infer/choice.h"
#include "core/infer/normalizer.h"
#include "core/infer/weights.h"
#include "core/util/error.h"

namespace tsrl {

void LoadLayerNorm(const WeightFile& w, const std::string& name, int dims,
                   std::vector<float>* gamma, std::vector<float>* beta) {
  *gamma = w.Get(name + ".weight", {dims}).data;
  *beta = w.Get(name + ".bias", {dims}).data;
}

MultiHeadAttention MultiHeadAttention::FromWeights(const WeightFile& w, const std::string& prefix,
                                                   int heads) {
  MultiHeadAttention a;
  a.q_ = Mlp::FromWeights(w, prefix + ".q", Activation::kNone);
  a.k_ = Mlp::FromWeights(w, prefix + ".k", Activation::kNone);
  a.v_ = Mlp::FromWeights(w, prefix + ".v", Activation::kNone);
  a.o_ = Mlp::FromWeights(w, prefix + ".o", Activation::kNone);
  a.heads_ = heads;
  if (a.q_.out() % heads != 0)
    throw UsageError(prefix + ": " + std::to_string(heads) + " heads do not divide width " +
                     std::to_string(a.q_.out()));
  return a;
}

void MultiHeadAttention::Forward(const float* x, int nq, const float* y, int nk,
                                 const uint8_t* key_mask, float* out) {
  const int e = q_.out(), dh = e / heads_;
  const float* q = q_.Forward(x, nq);
  qs_.assign(q, q + size_t(nq) * e);
  const float* k = k_.Forward(y, nk);
  ks_.assign(k, k + size_t(nk) * e);
  const float* v = v_.Forward(y, nk);
  vs_.assign(v, v + size_t(nk) * e);
  ctx_.assign(size_t(nq) * e, 0.f);
  scores_.resize(nk);
  const float scale = 1.0f / std::sqrt(float(dh));
  for (int r = 0; r < nq; ++r)
    for (int a = 0; a < heads_; ++a) {
      const float* qi = &qs_[size_t(r) * e + a * dh];
      float hi = -1e30f;
      for (int c = 0; c < nk; ++c) {
        float s = kMaskedLogitF;
        if (!key_mask || key_mask[c]) {
          const float* kc = &ks_[size_t(c) * e + a * dh];
          s = 0;
          for (int d = 0; d < dh; ++d) s += qi[d] * kc[d];
          s *= scale;
        }
        scores_[c] = s;
        hi = std::max(hi, s);
      }
      float sum = 0;
      for (int c = 0; c < nk; ++c) sum += (scores_[c] = std::exp(scores_[c] - hi));
      float* ci = &ctx_[size_t(r) * e + a * dh];
      for (int c = 0; c < nk; ++c) {
        const float p = scores_[c] / sum;
        const float* vc = &vs_[size_t(c) * e + a * dh];
        for (int d = 0; d < dh; ++d) ci[d] += p * vc[d];
      }
    }
  const float* o = o_.Forward(ctx_.data(), nq);
  std::copy(o, o + size_t(nq) * e, out);
}

TransformerLayer TransformerLayer::FromWeights(const WeightFile& w, const std::string& prefix,
                                               int heads) {
  TransformerLayer t;
  t.attn_ = MultiHeadAttention::FromWeights(w, prefix + ".attn", heads);
  t.ff_ = Mlp::FromWeights(w, prefix + ".ff", Activation::kRelu);
  const int e = t.attn_.embed();
  LoadLayerNorm(w, prefix + ".norm1", e, &t.gamma1_, &t.beta1_);
  LoadLayerNorm(w, prefix + ".norm2", e, &t.gamma2_, &t.beta2_);
  return t;
}

void TransformerLayer::Forward(float* x, int n, const uint8_t* key_mask) {
  const int e = attn_.embed();
  const size_t size = size_t(n) * e;
  a_.resize(size);
  attn_.Forward(x, n, x, n, key_mask, a_.data());
  for (size_t k = 0; k < size; ++k) x[k] += a_[k];
  LayerNormForward(gamma1_.data(), beta1_.data(), e, x, n);
  const float* f = ff_.Forward(x, n);
  for (size_t k = 0; k < size; ++k) x[k] += f[k];
  LayerNormForward(gamma2_.data(), beta2_.data(), e, x, n);
}

SetEncoder SetEncoder::FromWeights(const WeightFile& w, const std::string& in,
                                   const std::string& layers, int count, int heads) {
  SetEncoder s;
  s.in_ = Mlp::FromWeights(w, in, Activation::kNone);
  for (int l = 0; l < count; ++l)
    s.layers_.push_back(TransformerLayer::FromWeights(w, layers + "." + std::to_string(l), heads));
  return s;
}

void SetEncoder::Forward(const std::vector<float>& rows, int n, int f, const RunningMeanStd& norm,
                         const std::vector<float>& g, const uint8_t* key_mask,
                         std::vector<float>* out) {
  const int width = f + static_cast<int>(g.size());
  buf_.resize(size_t(n) * width);
  for (int r = 0; r < n; ++r) {
    float* dst = &buf_[size_t(r) * width];
    std::copy_n(&rows[size_t(r) * f], f, dst);
    norm.Normalize(dst, 1);
    std::copy(g.begin(), g.end(), dst + f);
  }
  const float* h = in_.Forward(buf_.data(), n);
  out->assign(h, h + size_t(n) * in_.out());
  for (auto& layer : layers_) layer.Forward(out->data(), n, key_mask);
}

void MaskedMean(const float* rows, const uint8_t* mask, int n, int e, std::vector<float>* out) {
  out->assign(e, 0.f);
  int count = 0;
  for (int r = 0; r < n; ++r) count += mask[r] != 0;
  for (int r = 0; r < n; ++r)
    if (mask[r])
      for (int d = 0; d < e; ++d) (*out)[d] += rows[size_t(r) * e + d] / std::max(1, count);
}

}  // namespace tsrl
