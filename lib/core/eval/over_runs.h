#pragma once
// Comparisons over training runs (docs/methods.md §16). One training run is one sample of a
// learned method: its Δ against a baseline depends on the training seed as well as on the
// episodes. With several runs per method, tsrl estimates Δ with a two-level paired bootstrap —
// resample each side's training runs, then the shared (day, seed) episodes, the same episodes
// for both sides — and reports the probability of improvement and how much of Δ's variance
// the training seed contributes, after Agarwal et al. (NeurIPS 2021, the rliable library).
// With one run a side the interval is the paired Student-t one of paired.h.

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/eval/paired.h"

namespace tsrl {

// A method's profits on the shared episodes: runs[r][e] is training run r on episode e. Every
// run holds the same episodes in the same order, and so does the other side of a comparison.
// A method that is not trained (a heuristic) is one run.
using RunProfits = std::vector<std::vector<double>>;

struct BootstrapOptions {
  int reps = 2000;    // stats.bootstrap_reps
  uint64_t seed = 0;  // stats.bootstrap_seed
};

// How the two sides' runs relate. kIndependent: different models (TSRL against DECO), each
// side's runs drawn on their own. kSameRuns: run r of both sides is the same trained model flown
// two ways (w/o VS against TSRL, DECO+max against DECO), so a draw takes both sides' run r
// together and p_improve compares each run with itself.
enum class RunPairing { kIndependent, kSameRuns };

struct RunsComparison {
  int runs_a = 0, runs_b = 0;
  // b against the reference a over the shared episodes: the means are the means of the runs'
  // means; delta.n is the number of episodes.
  PairedDelta delta;
  bool bootstrapped = false;  // the interval is the two-level bootstrap's (false: paired t)
  // P(a random run of b beats a random run of a on a random shared episode); ties count half.
  double p_improve = 0, p_improve_low = 0, p_improve_high = 0;
  // The share of Δ's variance that comes from the training runs rather than the episodes;
  // NaN when each side has one run (the training seed's share cannot be estimated).
  double train_share = std::numeric_limits<double>::quiet_NaN();
};

// b against the reference a. Throws std::invalid_argument when a side has no run, the runs do
// not all hold the same number of episodes, or kSameRuns sides have different run counts.
RunsComparison CompareRuns(const RunProfits& a, const RunProfits& b,
                           const BootstrapOptions& options,
                           RunPairing pairing = RunPairing::kIndependent);

// One bootstrap draw's statistics, given how many times each run of a, each run of b and each
// episode was drawn (counts_a sums to a's runs, counts_e to the episodes).
struct ResampledStats {
  double delta = 0, p_improve = 0;
};
ResampledStats Resampled(const RunProfits& a, const RunProfits& b, const std::vector<int>& counts_a,
                         const std::vector<int>& counts_b, const std::vector<int>& counts_e,
                         RunPairing pairing = RunPairing::kIndependent);

// The interquartile mean: the mean of the values left after dropping the lowest and the highest
// floor(n / 4) (scipy.stats.trim_mean(x, 0.25), as rliable computes it). 0 for none.
double InterquartileMean(std::vector<double> values);

// A training seed's share as the stdout tables print it: "40 %", or "-" for NaN (one run a side).
std::string TrainShareText(double share);

// The sample standard deviation (n − 1) of the runs' means; NaN for fewer than two runs.
double BetweenRunStd(const RunProfits& runs);

}  // namespace tsrl
