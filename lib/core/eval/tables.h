#pragma once
// The result tables (docs/formats.md §6): results.csv (one row per method x fleet size x day x
// seed) and summary.csv (the paper's Table 2 layout), and the readable table printed to stdout.

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/eval/over_runs.h"

namespace tsrl {

struct ResultRow {
  std::string city;
  bool synthetic = false;
  std::string method;
  bool baseline = true;
  std::string speed;  // the registered speed controller it flew
  int uavs = 0;
  std::string date;
  uint64_t seed = 0;
  std::optional<uint64_t> train_seed;  // high.train.seed of the run flown; none for heuristics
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
  bool delta_significant = false;   // the 95 % interval excludes 0
  bool delta_bootstrapped = false;  // the interval is over training runs too (over_runs.h)
  double p_improve = 0, p_improve_low = 0, p_improve_high = 0;    // with has_delta
  double train_share = std::numeric_limits<double>::quiet_NaN();  // NaN: one run a side
  double decision_ms = 0, profit_over_ub = 0;
  int days = 0, seeds = 0;
  bool trained = false;                // its rows name a training seed (a learned method's runs)
  std::optional<uint64_t> train_seed;  // SummariseRuns: the run
  int runs = 1;                        // training runs (distinct train_seed); 1 for a heuristic
  double train_std = std::numeric_limits<double>::quiet_NaN();  // between runs; NaN for one
  double profit_iqm = 0;  // interquartile mean over runs x episodes
  std::string speed;
  // Against the fixed reference (stats.reference, SFG by default) flown by the same speed
  // controller, paired as Δ is; false for the reference's own rows and where it is absent.
  std::string reference;
  bool has_reference_delta = false;
  double delta_vs_reference = 0, reference_ci_low = 0, reference_ci_high = 0;
};

// Groups results by (city, method, uavs) in first-appearance order; a group's rows may come from
// several training runs (train_seed). profit_mean is the mean of the runs' means, profit_std the
// population standard deviation over runs x days x seeds; Δ is the paired difference to the best
// baseline (highest mean) over the episodes every run of both played, as fractions of that
// baseline's mean, with its 95 % interval: paired t with one run a side, else the two-level
// bootstrap of over_runs.h with `bootstrap`.
// Every row is also compared with `reference` (a method label without its +speed, e.g. "SFG";
// empty: none) flown by the same speed controller, the same way.
std::vector<SummaryRow> Summarise(const std::vector<ResultRow>& rows,
                                  const BootstrapOptions& bootstrap = {},
                                  const std::string& reference = "");
// One row per training run of every trained method (city, method, uavs, train_seed), each
// against the best baseline of Summarise (over all its runs): runs.csv.
std::vector<SummaryRow> SummariseRuns(const std::vector<ResultRow>& rows,
                                      const BootstrapOptions& bootstrap = {});

// What eval appends to the label of a method trained from scratch (high.train.init = random).
inline constexpr std::string_view kScratchSuffix = " (scratch)";
// ... and of one cloned from the Rollout planner (high.train.teacher = rollout).
inline constexpr std::string_view kRolloutTeacherSuffix = " (rollout teacher)";

std::string ResultsCsv(const std::vector<ResultRow>& rows);
std::string SummaryCsv(const std::vector<SummaryRow>& rows);
std::string RunsCsv(const std::vector<SummaryRow>& runs);
// The paper's Table 2 layout: one line per method, Profit (x1e4) +- std, Δ and T (ms) per fleet
// size.
std::string FormatSummaryTable(const std::vector<SummaryRow>& rows);

// Linear-interpolated percentile (numpy's default), p in [0, 100]; 0 for an empty set.
double Percentile(std::vector<double> values, double p);

}  // namespace tsrl
