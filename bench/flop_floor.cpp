#include "flop_floor.h"

#include <ATen/record_function.h>
#include <immintrin.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <map>
#include <mutex>

#include "learn/training_log.h"

namespace tsrl::bench {
namespace {

constexpr int kChains = 12;  // > FMA latency x pipes (4 x 2 on Zen 3, 4 x 2 on Skylake-X)

__attribute__((target("avx2,fma"))) float FmaChainsAvx2(int64_t iterations) {
  __m256 acc[kChains];
  for (int j = 0; j < kChains; ++j) acc[j] = _mm256_set1_ps(1.0f + j * 1e-3f);
  const __m256 a = _mm256_set1_ps(0.999999f), b = _mm256_set1_ps(1e-7f);
  for (int64_t i = 0; i < iterations; ++i)
    for (int j = 0; j < kChains; ++j) acc[j] = _mm256_fmadd_ps(acc[j], a, b);
  float sum = 0, lanes[8];
  for (int j = 0; j < kChains; ++j) {
    _mm256_storeu_ps(lanes, acc[j]);
    for (float v : lanes) sum += v;
  }
  return sum;
}

__attribute__((target("avx512f"))) float FmaChainsAvx512(int64_t iterations) {
  __m512 acc[kChains];
  for (int j = 0; j < kChains; ++j) acc[j] = _mm512_set1_ps(1.0f + j * 1e-3f);
  const __m512 a = _mm512_set1_ps(0.999999f), b = _mm512_set1_ps(1e-7f);
  for (int64_t i = 0; i < iterations; ++i)
    for (int j = 0; j < kChains; ++j) acc[j] = _mm512_fmadd_ps(acc[j], a, b);
  float sum = 0, lanes[16];
  for (int j = 0; j < kChains; ++j) {
    _mm512_storeu_ps(lanes, acc[j]);
    for (float v : lanes) sum += v;
  }
  return sum;
}

// The running counter (one GemmPhaseCounter at a time): multiply-adds since the last mark, and
// per phase.
std::mutex counter_mutex;
double pending_macs = 0;
std::map<std::string, double> counted;

// The multiply-adds of one GEMM call, 0 for anything else.
double GemmMacs(const at::RecordFunction& fn) {
  const char* name = fn.name();
  const auto inputs = fn.inputs();
  auto tensor = [&](size_t i) { return i < inputs.size() && inputs[i].isTensor(); };
  // mm(a, b), bmm(a, b); addmm(c, a, b), baddbmm(c, a, b): a [.., n, k] x b [.., k, m]
  size_t first;
  if (!std::strcmp(name, "aten::mm") || !std::strcmp(name, "aten::bmm"))
    first = 0;
  else if (!std::strcmp(name, "aten::addmm") || !std::strcmp(name, "aten::baddbmm"))
    first = 1;
  else
    return 0;
  if (!tensor(first) || !tensor(first + 1)) return 0;
  const at::Tensor& a = inputs[first].toTensor();
  const at::Tensor& b = inputs[first + 1].toTensor();
  const double batch = a.dim() == 3 ? static_cast<double>(a.size(0)) : 1.0;
  return batch * a.size(-2) * a.size(-1) * b.size(-1);
}

void OnMark(std::string_view phase) {
  std::lock_guard<std::mutex> lock(counter_mutex);
  counted[std::string(phase)] += pending_macs;
  pending_macs = 0;
}

std::unique_ptr<at::ObserverContext> OnOperator(const at::RecordFunction& fn) {
  const double macs = GemmMacs(fn);
  if (macs > 0) {
    std::lock_guard<std::mutex> lock(counter_mutex);
    pending_macs += macs;
  }
  return nullptr;
}

}  // namespace

double MeasureFp32PeakFlops() {
  const bool avx512 = __builtin_cpu_supports("avx512f");
  const int lanes = avx512 ? 16 : 8;
  const int64_t iterations = 20'000'000;
  double best = 0;
  for (int run = 0; run < 5; ++run) {
    const auto start = std::chrono::steady_clock::now();
    volatile float sink = avx512 ? FmaChainsAvx512(iterations) : FmaChainsAvx2(iterations);
    (void)sink;
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    best = std::max(best, 2.0 * lanes * kChains * iterations / seconds);
  }
  return best;
}

GemmPhaseCounter::GemmPhaseCounter() {
  counted.clear();
  pending_macs = 0;
  PhaseClock::SetMarkObserver(&OnMark);
  handle_ = at::addGlobalCallback(
      at::RecordFunctionCallback(&OnOperator)
          .needsInputs(true)
          .scopes({at::RecordScope::FUNCTION, at::RecordScope::BACKWARD_FUNCTION}));
}

GemmPhaseCounter::~GemmPhaseCounter() {
  at::removeCallback(handle_);
  PhaseClock::SetMarkObserver(nullptr);
}

double GemmPhaseCounter::Total(const std::string& phase) const {
  double total = 0;
  for (const auto& [name, macs] : counted)
    if (name == phase || name.rfind(phase + ": ", 0) == 0) total += macs;
  return total;
}

}  // namespace tsrl::bench
