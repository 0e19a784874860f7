#pragma once
// Dense layers for torch-free inference: y = act(x W + b) over a batch of rows, with W stored
// input-major (in x out). The kernel is compiled for AVX-512, AVX2+FMA and baseline x86-64
// and picked at run time, so one binary runs everywhere and uses what the CPU has (results are
// identical on one machine; across instruction sets they differ in the last bits, like
// libtorch's).

#include <memory>
#include <string>
#include <vector>

namespace tsrl {

class WeightFile;

enum class Activation { kNone, kTanh, kRelu };

struct DenseLayer {
  int in = 0, out = 0;
  std::vector<float> weight;  // in x out
  std::vector<float> bias;    // out
  Activation act = Activation::kNone;
  // Optional layer normalisation after the affine map (torch's nn.LayerNorm over `out`, eps
  // 1e-5), followed by `norm_act`; empty = none (then `act` is fused into the kernel).
  std::vector<float> norm_gamma, norm_beta;
  Activation norm_act = Activation::kNone;
};

// In place over rows x dims: (x - mean) / sqrt(var + 1e-5) * gamma + beta, per row.
void LayerNormForward(const float* gamma, const float* beta, int dims, float* x, int rows);

// y[rows x out] = act(x[rows x in] W + b). `y` must hold rows * out floats.
void DenseForward(const DenseLayer& layer, const float* x, int rows, float* y);

// A stack of dense layers with reusable scratch buffers (not thread-safe: one per worker).
// Copies share the weights, which never change once built, and get their own scratch: a model
// loaded once serves every worker.
class Mlp {
 public:
  Mlp() = default;
  // Layers "<prefix>.<k>.weight" (out x in, torch's nn.Linear layout) and ".bias", k = 0, 1, ...;
  // `act` applies to every layer but the last. A layer with "<prefix>.<k>.norm.weight" and
  // ".norm.bias" is layer-normalised before its activation.
  static Mlp FromWeights(const WeightFile& file, const std::string& prefix, Activation act);
  void AddLayer(DenseLayer layer);

  int in() const { return layers().empty() ? 0 : layers().front().in; }
  int out() const { return layers().empty() ? 0 : layers().back().out; }
  // Returns a pointer to rows x out() outputs, valid until the next call.
  const float* Forward(const float* x, int rows);
  const std::vector<DenseLayer>& layers() const;

 private:
  std::shared_ptr<const std::vector<DenseLayer>> layers_;
  std::vector<float> a_, b_;
};

// Which kernel the CPU got ("x86-64-v4", "x86-64-v3" or "x86-64"), for manifests and benches.
std::string DenseKernelIsa();

}  // namespace tsrl
