#pragma once
// libtorch twins of core/infer/attention.h (MultiHeadAttention, TransformerLayer) (same weight
// names, tested to agree): multi-head attention with a key mask, and a post-norm transformer
// encoder layer.

#include <torch/torch.h>

#include <string>

namespace tsrl {

class WeightFile;

struct MultiHeadAttentionNetImpl : torch::nn::Module {
  // Queries of width `query_in`, keys/values of width `key_in`, projected to `embed`.
  MultiHeadAttentionNetImpl(int query_in, int key_in, int embed, int heads);
  // x [B, nq, Q], y [B, nk, K], key_mask [B, nk] bool (undefined = all keys) -> [B, nq, E].
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& y,
                        const torch::Tensor& key_mask);
  void Export(WeightFile* out, const std::string& prefix);
  torch::nn::Linear q{nullptr}, k{nullptr}, v{nullptr}, o{nullptr};
  int heads;
};
TORCH_MODULE(MultiHeadAttentionNet);

struct TransformerLayerNetImpl : torch::nn::Module {
  TransformerLayerNetImpl(int embed, int heads, int feed_forward);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& key_mask);
  void Export(WeightFile* out, const std::string& prefix);
  MultiHeadAttentionNet attn{nullptr};
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Linear ff0{nullptr}, ff1{nullptr};
};
TORCH_MODULE(TransformerLayerNet);

// The tokens of a set: Linear([rows ; g]) then transformer layers (core's SetEncoder).
struct SetEncoderNetImpl : torch::nn::Module {
  SetEncoderNetImpl(int features, int embed, int heads, int feed_forward, int layers);
  // rows [B, n, f], global [B, F_g], key_mask [B, n] (undefined = all) -> [B, n, E].
  torch::Tensor forward(const torch::Tensor& rows, const torch::Tensor& global,
                        const torch::Tensor& key_mask);
  void Export(WeightFile* out, const std::string& in, const std::string& layers);
  torch::nn::Linear in{nullptr};
  std::vector<TransformerLayerNet> layers;
};
TORCH_MODULE(SetEncoderNet);

// The mean over the rows [B, n, E] with mask [B, n] true (zeros when none): [B, E].
torch::Tensor MaskedMean(const torch::Tensor& rows, const torch::Tensor& mask);

void PutLayerNorm(WeightFile* out, const std::string& name, const torch::nn::LayerNorm& norm);
void PutVector(WeightFile* out, const std::string& name, const torch::Tensor& t);

}  // namespace tsrl
