#pragma once
// Paired comparisons (docs/methods.md §15): two methods played on the same (day, seed) episodes
// differ by the mean of their per-episode differences, with a 95 % confidence interval from
// Student's t over those differences. Pairing removes the day-to-day wind noise that both
// methods share (a day's std is ~30 % of its mean), so a difference far smaller than that noise
// can still be told from it. Every Δ tsrl prints or selects on comes from here.

#include <algorithm>
#include <cmath>
#include <span>
#include <string>

namespace tsrl {

struct PairedDelta {
  int n = 0;  // episodes compared
  double mean_a = 0, mean_b = 0;
  double delta = 0;                // mean of (b - a)
  double ci_low = 0, ci_high = 0;  // 95 % interval of delta; equal to delta when n < 2
  // Relative to the reference a, as fractions (Δ = +0.03 is 3 % better).
  double relative() const { return mean_a != 0 ? delta / mean_a : 0; }
  double relative_low() const { return mean_a != 0 ? ci_low / mean_a : 0; }
  double relative_high() const { return mean_a != 0 ? ci_high / mean_a : 0; }
  // The interval excludes 0 by more than one part per million of the reference: identical runs
  // summed in another order, or an airspeed that differs from v_max in the sixth digit, are
  // ties, not differences a table should star.
  bool significant() const {
    const double eps = 1e-6 * std::max(1.0, std::abs(mean_a));
    return n > 1 && (ci_low > eps || ci_high < -eps);
  }
};

// b against the reference a; a[k] and b[k] are the same episode. Throws std::invalid_argument
// when the lengths differ.
PairedDelta ComparePaired(std::span<const double> a, std::span<const double> b);

double Mean(std::span<const double> values);  // 0 for none

// The two-sided 95 % quantile of Student's t with `dof` degrees of freedom (1.96 as dof grows).
double StudentT975(int dof);

// "+3.1 % [+0.4, +5.8]" and the like, for tables and logs.
std::string FormatRelative(const PairedDelta& d);

}  // namespace tsrl
