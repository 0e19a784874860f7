// The dense kernel, in one version per instruction set. GCC's generic vectors are as wide as the
// target's registers: 16 floats for AVX-512, 8 for AVX2, 4 for SSE. (One 16-float type for every
// target, as before, made GCC lower the AVX2 version through the stack, every splat as 16 scalar
// stores: 30 times slower than its arithmetic.) Each output is its bias plus the products in
// order of k in every version and tile, so the width does not change the bits on one machine.
#pragma GCC optimize("O3", "fp-contract=fast")
#pragma GCC diagnostic ignored "-Wpsabi"  // vector arguments of always-inline helpers only

#include "core/infer/dense.h"

#include <cmath>
#include <cstring>
#include <stdexcept>

#include "core/infer/weights.h"
#include "core/util/error.h"

namespace tsrl {

namespace {

typedef float V16 __attribute__((vector_size(64), aligned(4)));
typedef float V8 __attribute__((vector_size(32), aligned(4)));
typedef float V4 __attribute__((vector_size(16), aligned(4)));
// DenseForward takes the tiled kernel when `out` is a multiple of this (every version's tile).
constexpr int kBlockColumns = 32;

#define TSRL_INLINE inline __attribute__((always_inline))

template <typename V>
TSRL_INLINE V Load(const float* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <typename V>
TSRL_INLINE void Store(float* p, V v) {
  std::memcpy(p, &v, sizeof v);
}
template <typename V>
TSRL_INLINE V Splat(float x) {
  return V{} + x;
}

// tanh for float by the clamped 13/6 rational approximation of Eigen's generic_fast_tanh_float
// (~3e-7 absolute).
template <typename V>
TSRL_INLINE V Tanh(V x) {
  const V lim = Splat<V>(7.90531110763549805f);
  x = x > lim ? lim : x;
  x = x < -lim ? -lim : x;
  const V x2 = x * x;
  V p = Splat<V>(-2.76076847742355e-16f);
  p = p * x2 + Splat<V>(2.00018790482477e-13f);
  p = p * x2 + Splat<V>(-8.60467152213735e-11f);
  p = p * x2 + Splat<V>(5.12229709037114e-08f);
  p = p * x2 + Splat<V>(1.48572235717979e-05f);
  p = p * x2 + Splat<V>(6.37261928875436e-04f);
  p = p * x2 + Splat<V>(4.89352455891786e-03f);
  p = x * p;
  V q = Splat<V>(1.19825839466702e-06f);
  q = q * x2 + Splat<V>(1.18534705686654e-04f);
  q = q * x2 + Splat<V>(2.26843463243900e-03f);
  q = q * x2 + Splat<V>(4.89352518554385e-03f);
  return p / q;
}

template <typename V>
TSRL_INLINE V Activate(V v, int act) {
  if (act == 1) return Tanh(v);
  if (act == 2) return v > 0 ? v : V{};
  return v;
}

// Columns in tiles of two vectors, rows in blocks of 4: 8 accumulators per tile, which with the
// two weight vectors and the splat fit the 16 registers of AVX2 and SSE.
template <typename V>
TSRL_INLINE void DenseTiled(const float* x, int rows, int in, const float* w, const float* bias,
                            int out, int act, float* y) {
  constexpr int kLanes = sizeof(V) / sizeof(float);
  int r = 0;
  for (; r + 4 <= rows; r += 4) {
    for (int j = 0; j < out; j += 2 * kLanes) {
      const V b0 = Load<V>(bias + j), b1 = Load<V>(bias + j + kLanes);
      V acc[4][2] = {{b0, b1}, {b0, b1}, {b0, b1}, {b0, b1}};
      for (int k = 0; k < in; ++k) {
        const V w0 = Load<V>(w + size_t(k) * out + j);
        const V w1 = Load<V>(w + size_t(k) * out + j + kLanes);
        for (int i = 0; i < 4; ++i) {
          const V a = Splat<V>(x[size_t(r + i) * in + k]);
          acc[i][0] += a * w0;
          acc[i][1] += a * w1;
        }
      }
      for (int i = 0; i < 4; ++i) {
        Store(y + size_t(r + i) * out + j, Activate(acc[i][0], act));
        Store(y + size_t(r + i) * out + j + kLanes, Activate(acc[i][1], act));
      }
    }
  }
  for (; r < rows; ++r) {
    for (int j = 0; j < out; j += 2 * kLanes) {
      V a0 = Load<V>(bias + j), a1 = Load<V>(bias + j + kLanes);
      for (int k = 0; k < in; ++k) {
        const V a = Splat<V>(x[size_t(r) * in + k]);
        a0 += a * Load<V>(w + size_t(k) * out + j);
        a1 += a * Load<V>(w + size_t(k) * out + j + kLanes);
      }
      Store(y + size_t(r) * out + j, Activate(a0, act));
      Store(y + size_t(r) * out + j + kLanes, Activate(a1, act));
    }
  }
}

__attribute__((target("arch=x86-64-v4"))) void DenseAvx512(const float* x, int rows, int in,
                                                           const float* w, const float* bias,
                                                           int out, int act, float* y) {
  DenseTiled<V16>(x, rows, in, w, bias, out, act, y);
}

__attribute__((target("arch=x86-64-v3"))) void DenseAvx2(const float* x, int rows, int in,
                                                         const float* w, const float* bias, int out,
                                                         int act, float* y) {
  DenseTiled<V8>(x, rows, in, w, bias, out, act, y);
}

void DenseBaseline(const float* x, int rows, int in, const float* w, const float* bias, int out,
                   int act, float* y) {
  DenseTiled<V4>(x, rows, in, w, bias, out, act, y);
}

// Any width (heads with one or a few outputs): plain loops.
void DenseScalar(const float* x, int rows, int in, const float* w, const float* bias, int out,
                 int act, float* y) {
  for (int r = 0; r < rows; ++r)
    for (int j = 0; j < out; ++j) {
      float s = bias[j];
      for (int k = 0; k < in; ++k) s += x[size_t(r) * in + k] * w[size_t(k) * out + j];
      if (act == 1) s = Tanh(Splat<V4>(s))[0];
      if (act == 2) s = s > 0 ? s : 0;
      y[size_t(r) * out + j] = s;
    }
}

// The version DenseForward runs on this machine.
int IsaLevel() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("x86-64-v4")) return 4;
  if (__builtin_cpu_supports("x86-64-v3")) return 3;
  return 1;
}

}  // namespace

void DenseForward(const DenseLayer& l, const float* x, int rows, float* y) {
  const int act = static_cast<int>(l.act);
  static const int isa = IsaLevel();
  const float* w = l.weight.data();
  const float* b = l.bias.data();
  if (l.out % kBlockColumns != 0)
    DenseScalar(x, rows, l.in, w, b, l.out, act, y);
  else if (isa == 4)
    DenseAvx512(x, rows, l.in, w, b, l.out, act, y);
  else if (isa == 3)
    DenseAvx2(x, rows, l.in, w, b, l.out, act, y);
  else
    DenseBaseline(x, rows, l.in, w, b, l.out, act, y);
}

std::string DenseKernelIsa() {
  switch (IsaLevel()) {
    case 4:
      return "x86-64-v4";
    case 3:
      return "x86-64-v3";
    default:
      return "x86-64";
  }
}

Mlp Mlp::FromWeights(const WeightFile& file, const std::string& prefix, Activation act) {
  std::vector<DenseLayer> layers;
  for (int k = 0;; ++k) {
    std::string name = prefix + "." + std::to_string(k);
    if (!file.Has(name + ".weight")) break;
    const NamedTensor& w = file.Get(name + ".weight");
    const NamedTensor& b = file.Get(name + ".bias", {w.rows()});
    DenseLayer layer;
    layer.out = static_cast<int>(w.rows());
    layer.in = static_cast<int>(w.cols());
    layer.weight.resize(w.data.size());
    for (int o = 0; o < layer.out; ++o)  // torch's out x in -> in x out
      for (int i = 0; i < layer.in; ++i)
        layer.weight[size_t(i) * layer.out + o] = w.data[size_t(o) * layer.in + i];
    layer.bias = b.data;
    layer.act = act;
    if (file.Has(name + ".norm.weight")) {
      layer.norm_gamma = file.Get(name + ".norm.weight", {w.rows()}).data;
      layer.norm_beta = file.Get(name + ".norm.bias", {w.rows()}).data;
      layer.norm_act = act;
      layer.act = Activation::kNone;
    }
    if (!layers.empty() && layers.back().out != layer.in)
      throw UsageError("layer " + name + " takes " + std::to_string(layer.in) +
                       " inputs, the previous gives " + std::to_string(layers.back().out));
    layers.push_back(std::move(layer));
  }
  if (layers.empty()) throw UsageError("no layers named " + prefix + ".0.weight");
  layers.back().act = Activation::kNone;
  layers.back().norm_act = Activation::kNone;
  Mlp mlp;
  mlp.layers_ = std::make_shared<const std::vector<DenseLayer>>(std::move(layers));
  return mlp;
}

void LayerNormForward(const float* gamma, const float* beta, int dims, float* x, int rows) {
  for (int r = 0; r < rows; ++r) {
    float* row = x + size_t(r) * dims;
    double mean = 0, var = 0;
    for (int d = 0; d < dims; ++d) mean += row[d];
    mean /= dims;
    for (int d = 0; d < dims; ++d) var += (row[d] - mean) * (row[d] - mean);
    const double inv = 1.0 / std::sqrt(var / dims + 1e-5);
    for (int d = 0; d < dims; ++d)
      row[d] = static_cast<float>((row[d] - mean) * inv) * gamma[d] + beta[d];
  }
}

void Mlp::AddLayer(DenseLayer layer) {
  auto layers = layers_ ? *layers_ : std::vector<DenseLayer>{};
  layers.push_back(std::move(layer));
  layers_ = std::make_shared<const std::vector<DenseLayer>>(std::move(layers));
}

const std::vector<DenseLayer>& Mlp::layers() const {
  static const std::vector<DenseLayer> kNone;
  return layers_ ? *layers_ : kNone;
}

const float* Mlp::Forward(const float* x, int rows) {
  const float* in = x;
  const std::vector<DenseLayer>& layers = this->layers();
  for (size_t k = 0; k < layers.size(); ++k) {
    std::vector<float>& out = k % 2 ? b_ : a_;
    size_t need = size_t(rows) * layers[k].out;
    if (out.size() < need) out.resize(need);
    const DenseLayer& layer = layers[k];
    DenseForward(layer, in, rows, out.data());
    if (!layer.norm_gamma.empty()) {
      LayerNormForward(layer.norm_gamma.data(), layer.norm_beta.data(), layer.out, out.data(),
                       rows);
      if (layer.norm_act == Activation::kRelu)
        for (size_t j = 0; j < need; ++j) out[j] = out[j] > 0 ? out[j] : 0;
      if (layer.norm_act == Activation::kTanh)
        for (size_t j = 0; j < need; ++j) out[j] = std::tanh(out[j]);
    }
    in = out.data();
  }
  return in;
}

}  // namespace tsrl
