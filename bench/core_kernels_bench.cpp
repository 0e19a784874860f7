// Kernel benchmarks of the core library (make bench), each on synthetic inputs, one thread, in
// CPU time (steadier than wall time on a shared machine):
//   sha256_mb_per_s         Sha256 over 1 MiB updates (Sha256OfFile's chunk)
//   sha256_rows_mb_per_s    Sha256 over 100-byte updates (the CSV readers' and writers' rows)
//   dense_actor30_us        Mlp forward of the velocity controller's actor shape (features ->
//                           256 -> 256 -> 1, tanh) for 30 UAVs
//   dense_128x128_rows30_us one 128 -> 128 dense layer, ReLU, 30 rows
//   transformer30_us        one transformer layer (embed 128, 4 heads, ff 256) over 30 tokens

#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "bench_results.h"
#include "core/infer/attention.h"
#include "core/infer/dense.h"
#include "core/infer/weights.h"
#include "core/sim/observation.h"
#include "core/util/rng.h"
#include "core/util/sha256.h"

namespace tsrl {
namespace {

std::vector<float> RandomFloats(size_t n, uint64_t seed) {
  Rng rng(seed);
  std::vector<float> v(n);
  for (auto& x : v) x = static_cast<float>(rng.Uniform() * 2 - 1);
  return v;
}

void BM_Sha256(benchmark::State& state) {
  const size_t chunk = static_cast<size_t>(state.range(0));
  const std::string data(size_t(1) << 24, 'x');  // 16 MiB
  for (auto _ : state) {
    Sha256 h;
    for (size_t at = 0; at + chunk <= data.size(); at += chunk) h.Update(data.data() + at, chunk);
    benchmark::DoNotOptimize(h.HexDigest());
  }
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(data.size() / chunk * chunk));
}
BENCHMARK(BM_Sha256)->Arg(1 << 20)->Arg(100)->Unit(benchmark::kMillisecond)->MinTime(1.0);

// Layers "<name>.k.weight" (out x in) and ".bias" of random values.
void PutLinear(WeightFile* w, const std::string& name, int in, int out, uint64_t seed) {
  const float scale = 1.0f / static_cast<float>(in);
  std::vector<float> weight = RandomFloats(size_t(in) * out, seed);
  for (auto& x : weight) x *= scale;
  w->Put(name + ".weight", {out, in}, std::move(weight));
  w->Put(name + ".bias", {out}, RandomFloats(out, seed + 1));
}

void BM_DenseActor30(benchmark::State& state) {
  const int features = SpeedObservation::kFeatures;
  WeightFile w;
  PutLinear(&w, "actor.0", features, 256, 1);
  PutLinear(&w, "actor.1", 256, 256, 3);
  PutLinear(&w, "actor.2", 256, 1, 5);
  Mlp actor = Mlp::FromWeights(w, "actor", Activation::kTanh);
  const std::vector<float> x = RandomFloats(size_t(30) * features, 7);
  for (auto _ : state) benchmark::DoNotOptimize(actor.Forward(x.data(), 30));
  state.SetLabel(DenseKernelIsa());
}
BENCHMARK(BM_DenseActor30)->Unit(benchmark::kMicrosecond)->MinTime(1.0);

void BM_Dense128Rows30(benchmark::State& state) {
  DenseLayer layer;
  layer.in = layer.out = 128;
  layer.weight = RandomFloats(128 * 128, 11);
  layer.bias = RandomFloats(128, 12);
  layer.act = Activation::kRelu;
  const std::vector<float> x = RandomFloats(30 * 128, 13);
  std::vector<float> y(30 * 128);
  for (auto _ : state) {
    DenseForward(layer, x.data(), 30, y.data());
    benchmark::DoNotOptimize(y.data());
  }
  state.SetLabel(DenseKernelIsa());
}
BENCHMARK(BM_Dense128Rows30)->Unit(benchmark::kMicrosecond)->MinTime(1.0);

void BM_Transformer30(benchmark::State& state) {
  const int e = 128;
  WeightFile w;
  for (const char* part : {"q", "k", "v", "o"})
    PutLinear(&w, std::string("layer.attn.") + part + ".0", e, e, 20 + part[0]);
  PutLinear(&w, "layer.ff.0", e, 256, 30);
  PutLinear(&w, "layer.ff.1", 256, e, 32);
  for (const char* norm : {"layer.norm1", "layer.norm2"}) {
    w.Put(std::string(norm) + ".weight", {e}, std::vector<float>(e, 1.0f));
    w.Put(std::string(norm) + ".bias", {e}, std::vector<float>(e, 0.0f));
  }
  TransformerLayer layer = TransformerLayer::FromWeights(w, "layer", 4);
  const std::vector<float> tokens = RandomFloats(size_t(30) * e, 40);
  std::vector<float> x;
  for (auto _ : state) {
    x = tokens;
    layer.Forward(x.data(), 30, nullptr);
    benchmark::DoNotOptimize(x.data());
  }
}
BENCHMARK(BM_Transformer30)->Unit(benchmark::kMicrosecond)->MinTime(1.0);

class Recorder : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      const std::string& name = r.benchmark_name();
      const double mb_per_s =
          r.counters.count("bytes_per_second") ? r.counters.at("bytes_per_second").value / 1e6 : 0;
      if (name.find("BM_Sha256/1048576") == 0)
        bench::RecordResult("sha256_mb_per_s", mb_per_s, "MB/s");
      if (name.find("BM_Sha256/100/") == 0)
        bench::RecordResult("sha256_rows_mb_per_s", mb_per_s, "MB/s");
      if (name.find("BM_DenseActor30") == 0)
        bench::RecordResult("dense_actor30_us", r.GetAdjustedCPUTime(), "us");
      if (name.find("BM_Dense128Rows30") == 0)
        bench::RecordResult("dense_128x128_rows30_us", r.GetAdjustedCPUTime(), "us");
      if (name.find("BM_Transformer30") == 0)
        bench::RecordResult("transformer30_us", r.GetAdjustedCPUTime(), "us");
    }
  }
};

}  // namespace
}  // namespace tsrl

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  tsrl::Recorder recorder;
  benchmark::RunSpecifiedBenchmarks(&recorder);
  return 0;
}
