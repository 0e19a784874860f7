#pragma once
// Attention building blocks for torch-free inference, composed by the dispatch policies:
// multi-head attention and a post-norm transformer encoder layer. Weight names follow the
// libtorch twins in learn/attention.h ("<prefix>.q.0", ".k.0", ".v.0", ".o.0"; a layer adds
// "<prefix>.attn", ".norm1", ".ff.0", ".ff.1", ".norm2"), tested against them to 1e-5.

#include <cstdint>
#include <string>
#include <vector>

#include "core/infer/dense.h"

namespace tsrl {

class WeightFile;

// softmax((x Wq)(y Wk)^T / sqrt(d_head) + bias) (y Wv) Wo per head, keys with mask 0 left out
// (a query with no key left attends uniformly, as libtorch's masked_fill(-1e9) does).
class MultiHeadAttention {
 public:
  static MultiHeadAttention FromWeights(const WeightFile& w, const std::string& prefix, int heads);
  int embed() const { return q_.out(); }
  // out[nq x E] for queries x[nq x E] over keys y[nk x E]; key_mask [nk] (null = all).
  void Forward(const float* x, int nq, const float* y, int nk, const uint8_t* key_mask, float* out);

 private:
  Mlp q_, k_, v_, o_;
  int heads_ = 1;
  std::vector<float> qs_, ks_, vs_, ctx_, scores_;
};

// x <- LN1(x + MHA(x, x)); x <- LN2(x + FF1(ReLU(FF0(x)))), over the tokens with mask 1 as keys.
class TransformerLayer {
 public:
  static TransformerLayer FromWeights(const WeightFile& w, const std::string& prefix, int heads);
  void Forward(float* x, int n, const uint8_t* key_mask);

 private:
  MultiHeadAttention attn_;
  Mlp ff_;
  std::vector<float> gamma1_, beta1_, gamma2_, beta2_;
  std::vector<float> a_;
};

class RunningMeanStd;

// The tokens of a set (UAVs or tasks): Linear([row normalised ; g]) ("<in>.0"), then transformer
// layers ("<layers>.0", "<layers>.1", ...) with the tokens of mask 1 as keys.
class SetEncoder {
 public:
  static SetEncoder FromWeights(const WeightFile& w, const std::string& in,
                                const std::string& layers, int count, int heads);
  // rows [n x f] as observed, g the normalised global row; out [n x E].
  void Forward(const std::vector<float>& rows, int n, int f, const RunningMeanStd& norm,
               const std::vector<float>& g, const uint8_t* key_mask, std::vector<float>* out);

 private:
  Mlp in_;
  std::vector<TransformerLayer> layers_;
  std::vector<float> buf_;
};

// The mean of the rows [n x e] with mask 1 (zeros when none) into out [e].
void MaskedMean(const float* rows, const uint8_t* mask, int n, int e, std::vector<float>* out);

// The LayerNorm "<name>.weight" / ".bias" of width `dims`.
void LoadLayerNorm(const WeightFile& w, const std::string& name, int dims,
                   std::vector<float>* gamma, std::vector<float>* beta);

}  // namespace tsrl
