#include "core/eval/over_runs.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/eval/tables.h"
#include "core/util/rng.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

size_t EpisodesOf(const RunProfits& a, const RunProfits& b) {
  if (a.empty() || b.empty()) throw std::invalid_argument("a comparison side has no run");
  const size_t n = a[0].size();
  for (const RunProfits* side : {&a, &b})
    for (const auto& run : *side)
      if (run.size() != n)
        throw std::invalid_argument("training runs hold different numbers of episodes");
  return n;
}

std::vector<double> RunMeans(const RunProfits& runs) {
  std::vector<double> means;
  for (const auto& run : runs) means.push_back(Mean(run));
  return means;
}

// Population variance (n in the denominator): the bootstrap's own.
double PopulationVariance(const std::vector<double>& v) {
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.empty() ? 0 : s / double(v.size());
}

// The exact bootstrap variances of Δ when only the runs are resampled (the episodes held) and
// when only the episodes are (the runs held); the share is the first over their sum.
double TrainingShare(const RunProfits& a, const RunProfits& b, size_t episodes,
                     RunPairing pairing) {
  if (a.size() < 2 && b.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> means_a = RunMeans(a), means_b = RunMeans(b);
  double var_runs = 0;
  if (pairing == RunPairing::kSameRuns) {  // one draw of runs moves both sides
    std::vector<double> differences;
    for (size_t r = 0; r < a.size(); ++r) differences.push_back(means_b[r] - means_a[r]);
    var_runs = PopulationVariance(differences) / double(a.size());
  } else {
    var_runs = PopulationVariance(means_a) / double(a.size()) +
               PopulationVariance(means_b) / double(b.size());
  }
  std::vector<double> per_episode(episodes);
  for (size_t e = 0; e < episodes; ++e) {
    double sum_a = 0, sum_b = 0;
    for (const auto& run : a) sum_a += run[e];
    for (const auto& run : b) sum_b += run[e];
    per_episode[e] = sum_b / double(b.size()) - sum_a / double(a.size());
  }
  const double var_episodes = PopulationVariance(per_episode) / double(episodes);
  const double total = var_runs + var_episodes;
  return total > 0 ? var_runs / total : 0;
}

void Draw(Rng* rng, std::vector<int>* counts) {
  std::fill(counts->begin(), counts->end(), 0);
  for (size_t k = 0; k < counts->size(); ++k) ++(*counts)[rng->UniformInt(counts->size())];
}

}  // namespace

ResampledStats Resampled(const RunProfits& a, const RunProfits& b, const std::vector<int>& counts_a,
                         const std::vector<int>& counts_b, const std::vector<int>& counts_e,
                         RunPairing pairing) {
  const size_t episodes = counts_e.size();
  // Each run's sum over the drawn episodes, then over the drawn runs.
  auto side_mean = [&](const RunProfits& runs, const std::vector<int>& counts) {
    double sum = 0;
    for (size_t r = 0; r < runs.size(); ++r) {
      if (!counts[r]) continue;
      double run_sum = 0;
      for (size_t e = 0; e < episodes; ++e) run_sum += counts_e[e] * runs[r][e];
      sum += counts[r] * run_sum;
    }
    return sum / (double(runs.size()) * double(episodes));
  };
  ResampledStats s;
  s.delta = side_mean(b, counts_b) - side_mean(a, counts_a);
  auto wins_of = [&](size_t ra, size_t rb) {  // over the drawn episodes, ties half
    double here = 0;
    for (size_t e = 0; e < episodes; ++e) {
      const double x = a[ra][e], y = b[rb][e];
      here += counts_e[e] * (y > x ? 1.0 : y == x ? 0.5 : 0.0);
    }
    return here;
  };
  double wins = 0;
  if (pairing == RunPairing::kSameRuns) {  // each run against itself
    for (size_t r = 0; r < a.size(); ++r)
      if (counts_a[r]) wins += counts_a[r] * wins_of(r, r);
    s.p_improve = wins / (double(a.size()) * double(episodes));
    return s;
  }
  for (size_t ra = 0; ra < a.size(); ++ra) {
    if (!counts_a[ra]) continue;
    for (size_t rb = 0; rb < b.size(); ++rb)
      if (counts_b[rb]) wins += double(counts_a[ra]) * counts_b[rb] * wins_of(ra, rb);
  }
  s.p_improve = wins / (double(a.size()) * double(b.size()) * double(episodes));
  return s;
}

RunsComparison CompareRuns(const RunProfits& a, const RunProfits& b,
                           const BootstrapOptions& options, RunPairing pairing) {
  const size_t episodes = EpisodesOf(a, b);
  if (pairing == RunPairing::kSameRuns && a.size() != b.size())
    throw std::invalid_argument("the same runs on both sides, but not as many on each");
  RunsComparison c;
  c.runs_a = static_cast<int>(a.size());
  c.runs_b = static_cast<int>(b.size());
  c.delta.n = static_cast<int>(episodes);
  if (episodes == 0) return c;
  c.delta.mean_a = Mean(RunMeans(a));
  c.delta.mean_b = Mean(RunMeans(b));
  c.delta.delta = c.delta.mean_b - c.delta.mean_a;
  const std::vector<int> all_a(a.size(), 1), all_b(b.size(), 1), all_e(episodes, 1);
  c.p_improve = Resampled(a, b, all_a, all_b, all_e, pairing).p_improve;
  c.p_improve_low = c.p_improve_high = c.p_improve;
  c.train_share = TrainingShare(a, b, episodes, pairing);
  c.bootstrapped = a.size() > 1 || b.size() > 1;
  // With one run a side the interval is the paired t one, whatever the bootstrap settings.
  c.delta.ci_low = c.delta.ci_high = c.delta.delta;
  if (!c.bootstrapped) {
    const PairedDelta t = ComparePaired(a[0], b[0]);
    c.delta.ci_low = t.ci_low;
    c.delta.ci_high = t.ci_high;
  }
  if (options.reps < 1 || episodes < 2) return c;
  // One stream of draws for both statistics: per repetition a's runs, b's runs (unless they
  // are a's), the episodes.
  Rng rng(options.seed);
  std::vector<int> counts_a(a.size()), counts_b(b.size()), counts_e(episodes);
  std::vector<double> deltas, wins;
  for (int k = 0; k < options.reps; ++k) {
    Draw(&rng, &counts_a);
    if (pairing == RunPairing::kSameRuns)
      counts_b = counts_a;
    else
      Draw(&rng, &counts_b);
    Draw(&rng, &counts_e);
    const ResampledStats s = Resampled(a, b, counts_a, counts_b, counts_e, pairing);
    deltas.push_back(s.delta);
    wins.push_back(s.p_improve);
  }
  if (c.bootstrapped) {
    c.delta.ci_low = Percentile(deltas, 2.5);
    c.delta.ci_high = Percentile(deltas, 97.5);
  }
  c.p_improve_low = Percentile(wins, 2.5);
  c.p_improve_high = Percentile(wins, 97.5);
  return c;
}

double InterquartileMean(std::vector<double> values) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const size_t cut = values.size() / 4;
  double sum = 0;
  for (size_t k = cut; k < values.size() - cut; ++k) sum += values[k];
  return sum / double(values.size() - 2 * cut);
}

double BetweenRunStd(const RunProfits& runs) {
  if (runs.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> means = RunMeans(runs);
  return std::sqrt(PopulationVariance(means) * double(means.size()) / double(means.size() - 1));
}

std::string TrainShareText(double share) {
  return std::isnan(share) ? "-" : FormatFixed(100 * share, 0) + " %";
}

}  // namespace tsrl
