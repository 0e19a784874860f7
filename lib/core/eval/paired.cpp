#include "core/eval/paired.h"

#include <cmath>
#include <stdexcept>

#include "core/util/strings.h"

namespace tsrl {

double Mean(std::span<const double> v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

double StudentT975(int dof) {
  static const double kTable[] = {0,     12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365,
                                  2.306, 2.262,  2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
                                  2.120, 2.110,  2.101, 2.093, 2.086, 2.080, 2.074, 2.069,
                                  2.064, 2.060,  2.056, 2.052, 2.048, 2.045, 2.042};
  if (dof < 1) return 0;
  if (dof <= 30) return kTable[dof];
  // Cornish-Fisher expansion about the normal quantile; within 1e-3 of the exact value here.
  const double z = 1.959964, v = dof;
  return z + (z * z * z + z) / (4 * v) +
         (5 * std::pow(z, 5) + 16 * z * z * z + 3 * z) / (96 * v * v);
}

PairedDelta ComparePaired(std::span<const double> a, std::span<const double> b) {
  if (a.size() != b.size()) throw std::invalid_argument("paired comparison of unequal lengths");
  PairedDelta d;
  d.n = static_cast<int>(a.size());
  if (d.n == 0) return d;
  double sum_a = 0, sum_b = 0;
  for (int k = 0; k < d.n; ++k) sum_a += a[k], sum_b += b[k];
  d.mean_a = sum_a / d.n;
  d.mean_b = sum_b / d.n;
  d.delta = d.mean_b - d.mean_a;
  d.ci_low = d.ci_high = d.delta;
  if (d.n < 2) return d;
  double ss = 0;
  for (int k = 0; k < d.n; ++k) {
    const double e = (b[k] - a[k]) - d.delta;
    ss += e * e;
  }
  const double se = std::sqrt(ss / (d.n - 1) / d.n);
  const double half = StudentT975(d.n - 1) * se;
  d.ci_low = d.delta - half;
  d.ci_high = d.delta + half;
  return d;
}

std::string FormatRelative(const PairedDelta& d) {
  auto pct = [](double v) { return (v > 0 ? "+" : "") + FormatFixed(100 * v, 1); };
  return pct(d.relative()) + " % [" + pct(d.relative_low()) + ", " + pct(d.relative_high()) + "]";
}

}  // namespace tsrl
