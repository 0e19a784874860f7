#pragma once
// The result tables (docs/formats.md §6): results.csv (one row per method x fleet size x day x
// seed) and summary.csv (the paper's Table 2 layout), and the readable table printed to stdout.

#include <string>
#include <vector>

namespace tsrl {

struct ResultRow {
  std::string city;
  bool synthetic = false;
  std::string method;
  bool baseline = true;
  int uavs = 0;
  std::string date;
  uint64_t seed = 0;
  double profit = 0, sensing_profit = 0, delivery_profit = 0, energy_cost = 0;
  int orders_total = 0, orders_done = 0, orders_late = 0, orders_unserved = 0;
  int sensing_total = 0, sensing_done = 0, sensing_expired = 0;
  double energy_kj = 0, upper_bound = 0;
  double decision_ms_p50 = 0, decision_ms_p99 = 0;
  std::vector<double> decision_ms;            // every decision, for the summary's median
  int forced_returns = 0, uavs_stranded = 0;  // not in the paper's tables; reported on stderr
};

struct SummaryRow {
  std::string city;
  bool synthetic = false;
  std::string method;
  bool baseline = true;
  int uavs = 0;
  double profit_mean = 0, profit_std = 0;
  bool has_delta = false;  // false for the best baseline itself and when there is no baseline
  // Paired over the (day, seed) episodes both played, as fractions of the best baseline's mean.
  double delta_vs_best_baseline = 0, delta_ci_low = 0, delta_ci_high = 0;
  bool delta_significant = false;  // the 95 % interval excludes 0
  double decision_ms = 0, profit_over_ub = 0;
  int days = 0, seeds = 0;
};

// Groups results by (city, method, uavs) in first-appearance order. profit_std is the
// population standard deviation over days x seeds; Δ is the paired mean difference to the best
// baseline (highest mean) over the episodes both played, with its 95 % interval, as fractions of
// that baseline's mean.
std::vector<SummaryRow> Summarise(const std::vector<ResultRow>& rows);

std::string ResultsCsv(const std::vector<ResultRow>& rows);
std::string SummaryCsv(const std::vector<SummaryRow>& rows);
// The paper's Table 2 layout: one line per method, Profit (x1e4) +- std, Δ and T (ms) per fleet
// size.
std::string FormatSummaryTable(const std::vector<SummaryRow>& rows);

// Linear-interpolated percentile (numpy's default), p in [0, 100]; 0 for an empty set.
double Percentile(std::vector<double> values, double p);

}  // namespace tsrl
