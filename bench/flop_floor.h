// The FLOP floor of training (make bench): this core's fp32 peak, measured, and the GEMM
// multiply-adds libtorch runs in each training phase, counted. A phase's floor is its
// multiply-adds x 2 / peak: the time it would take if every GEMM ran at peak and nothing else
// cost anything; achieved / floor says how far from that the phase is.
#pragma once

#include <cstdint>
#include <string>

namespace tsrl::bench {

// fp32 FLOP/s of one core: independent chains of fused multiply-adds on the widest vectors the
// CPU has (AVX-512, else AVX2 + FMA), in registers only; the best of a few runs.
double MeasureFp32PeakFlops();

// Counts the multiply-adds of every aten::mm, addmm, bmm and baddbmm (forward and backward) from
// construction to destruction, attributed to the phase of the next PhaseClock mark. One at a
// time.
class GemmPhaseCounter {
 public:
  GemmPhaseCounter();
  ~GemmPhaseCounter();
  GemmPhaseCounter(const GemmPhaseCounter&) = delete;
  GemmPhaseCounter& operator=(const GemmPhaseCounter&) = delete;

  // The multiply-adds counted in the phases named `phase` or "<phase>: <part>".
  double Total(const std::string& phase) const;

 private:
  uint64_t handle_;
};

}  // namespace tsrl::bench
