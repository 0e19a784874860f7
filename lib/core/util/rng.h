#pragma once
// Deterministic random numbers. The standard library's distributions differ between
// implementations, so every distribution tsrl draws from is written here: same seed, same
// numbers, on every machine.

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <string_view>

namespace tsrl {

// SplitMix64 step; also used to derive independent stream seeds.
inline uint64_t SplitMix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Mixes a base seed with tags (day index, seed, stream name hash, ...) into a new seed, so that
// e.g. the sensing tasks of (day, seed) never depend on what else was drawn.
uint64_t DeriveSeed(uint64_t base, std::initializer_list<uint64_t> tags);
uint64_t HashString(std::string_view s);

// xoshiro256** (Blackman & Vigna).
class Rng {
 public:
  explicit Rng(uint64_t seed = 0) { Seed(seed); }
  void Seed(uint64_t seed);

  uint64_t NextU64();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return (NextU64() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n), without modulo bias. n must be > 0.
  uint64_t UniformInt(uint64_t n);
  double Normal();  // standard normal (Box-Muller, both values used)
  double Normal(double mean, double stddev) { return mean + stddev * Normal(); }
  double LogNormal(double median, double sigma) { return median * std::exp(sigma * Normal()); }
  double Weibull(double shape, double scale);
  int64_t Poisson(double mean);

  // The whole generator state, for checkpoints.
  struct State {
    uint64_t s[4];
    bool has_spare;
    double spare;
  };
  State state() const { return {{s_[0], s_[1], s_[2], s_[3]}, has_spare_, spare_}; }
  void set_state(const State& st);

 private:
  uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0;
};

}  // namespace tsrl
