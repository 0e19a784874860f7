#include "core/util/rng.h"

namespace tsrl {

uint64_t HashString(std::string_view s) {
  uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

uint64_t DeriveSeed(uint64_t base, std::initializer_list<uint64_t> tags) {
  uint64_t state = base;
  uint64_t out = SplitMix64(state);
  for (uint64_t t : tags) {
    state ^= t + 0x632BE59BD9B4E019ull + (out << 6) + (out >> 2);
    out = SplitMix64(state);
  }
  return out;
}

void Rng::Seed(uint64_t seed) {
  uint64_t st = seed;
  for (auto& v : s_) v = SplitMix64(st);
  has_spare_ = false;
}

void Rng::set_state(const State& st) {
  for (int i = 0; i < 4; ++i) s_[i] = st.s[i];
  has_spare_ = st.has_spare;
  spare_ = st.spare;
}

static inline uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

uint64_t Rng::NextU64() {
  const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = Rotl(s_[3], 45);
  return result;
}

uint64_t Rng::UniformInt(uint64_t n) {
  // Lemire's nearly-divisionless method.
  unsigned __int128 m = static_cast<unsigned __int128>(NextU64()) * n;
  uint64_t low = static_cast<uint64_t>(m);
  if (low < n) {
    uint64_t threshold = -n % n;
    while (low < threshold) {
      m = static_cast<unsigned __int128>(NextU64()) * n;
      low = static_cast<uint64_t>(m);
    }
  }
  return static_cast<uint64_t>(m >> 64);
}

double Rng::Normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u1 = Uniform();
  while (u1 <= 0) u1 = Uniform();
  double u2 = Uniform();
  double r = std::sqrt(-2.0 * std::log(u1));
  double theta = 2.0 * M_PI * u2;
  spare_ = r * std::sin(theta);
  has_spare_ = true;
  return r * std::cos(theta);
}

double Rng::Weibull(double shape, double scale) {
  double u = Uniform();
  return scale * std::pow(-std::log1p(-u), 1.0 / shape);
}

int64_t Rng::Poisson(double mean) {
  if (mean <= 0) return 0;
  if (mean < 30) {  // Knuth: multiply uniforms until below e^-mean
    double limit = std::exp(-mean), p = 1.0;
    int64_t k = 0;
    while (true) {
      p *= Uniform();
      if (p <= limit) return k;
      ++k;
    }
  }
  // Atkinson's rejection method (1979) for large means; exact.
  const double c = 0.767 - 3.36 / mean;
  const double beta = M_PI / std::sqrt(3.0 * mean);
  const double alpha = beta * mean;
  const double k = std::log(c) - mean - std::log(beta);
  while (true) {
    double u = Uniform();
    if (u <= 0 || u >= 1) continue;
    double x = (alpha - std::log((1.0 - u) / u)) / beta;
    int64_t n = static_cast<int64_t>(std::floor(x + 0.5));
    if (n < 0) continue;
    double v = Uniform();
    if (v <= 0) continue;
    double y = alpha - beta * x;
    double t = 1.0 + std::exp(y);
    double lhs = y + std::log(v / (t * t));
    double rhs = k + n * std::log(mean) - std::lgamma(n + 1.0);
    if (lhs <= rhs) return n;
  }
}

}  // namespace tsrl
