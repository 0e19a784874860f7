// Comparisons over training runs: the two-level paired bootstrap, the probability of
// improvement, the training seed's share of the variance, the IQM (docs/methods.md §16).
#include "core/eval/over_runs.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/eval/tables.h"

namespace tsrl {
namespace {

const BootstrapOptions kOptions{4000, 7};

// Two runs whose per-episode difference to the baseline is constant (1 and 3): pairing cancels
// the episodes' own spread (10, 20, 30), so Δ* depends only on which runs are drawn — {1,1},
// {1,3} or {3,3}, a quarter, a half and a quarter of the time: the interval is [1, 3].
TEST(CompareRuns, PairingLeavesOnlyTheTrainingRunsSpread) {
  const RunProfits baseline = {{10, 20, 30}};
  const RunProfits method = {{11, 21, 31}, {13, 23, 33}};
  const RunsComparison c = CompareRuns(baseline, method, kOptions);
  EXPECT_TRUE(c.bootstrapped);
  EXPECT_EQ(c.runs_a, 1);
  EXPECT_EQ(c.runs_b, 2);
  EXPECT_EQ(c.delta.n, 3);
  EXPECT_DOUBLE_EQ(c.delta.mean_a, 20);
  EXPECT_DOUBLE_EQ(c.delta.mean_b, 22);
  EXPECT_DOUBLE_EQ(c.delta.delta, 2);
  EXPECT_NEAR(c.delta.ci_low, 1, 1e-9);
  EXPECT_NEAR(c.delta.ci_high, 3, 1e-9);
  EXPECT_DOUBLE_EQ(c.train_share, 1);  // the episodes add nothing
  EXPECT_DOUBLE_EQ(c.p_improve, 1);
  EXPECT_DOUBLE_EQ(c.p_improve_low, 1);
  EXPECT_DOUBLE_EQ(c.p_improve_high, 1);
}

// Two runs x three episodes against one baseline run, by hand:
//   differences run 0: 2, 0, 1 (mean 1); run 1: 3, 4, 3 (mean 10/3); Δ = 13/6.
//   runs alone: var = popvar(1, 10/3) / 2 = 49/72; episodes alone: per-episode Δ 2.5, 2, 2,
//   var = (1/18) / 3 = 1/54; the training share is (49/72) / (49/72 + 1/54) = 147/151.
//   p_improve: run 0 wins 2 episodes and ties one, run 1 wins 3: (2.5 + 3) / 6 = 11/12.
TEST(CompareRuns, TwoRunsByThreeEpisodesByHand) {
  const RunProfits baseline = {{10, 20, 30}};
  const RunProfits method = {{12, 20, 31}, {13, 24, 33}};
  const RunsComparison c = CompareRuns(baseline, method, kOptions);
  EXPECT_NEAR(c.delta.delta, 13.0 / 6, 1e-12);
  EXPECT_NEAR(c.delta.relative(), 13.0 / 6 / 20, 1e-12);
  EXPECT_NEAR(c.train_share, 147.0 / 151, 1e-12);
  EXPECT_NEAR(c.p_improve, 11.0 / 12, 1e-12);

  // The bootstrap's quantiles against the exact distribution of its 2^2 x 3^3 equally likely
  // draws (counts enumerated here), within Monte Carlo error.
  std::vector<double> exact_delta, exact_wins;
  for (int r0 = 0; r0 < 2; ++r0)
    for (int r1 = 0; r1 < 2; ++r1)
      for (int e0 = 0; e0 < 3; ++e0)
        for (int e1 = 0; e1 < 3; ++e1)
          for (int e2 = 0; e2 < 3; ++e2) {
            std::vector<int> runs(2, 0), episodes(3, 0);
            ++runs[r0], ++runs[r1], ++episodes[e0], ++episodes[e1], ++episodes[e2];
            const ResampledStats s = Resampled(baseline, method, {1}, runs, episodes);
            exact_delta.push_back(s.delta);
            exact_wins.push_back(s.p_improve);
          }
  // Weighted by multiplicity through the enumeration itself; quantiles of a discrete
  // distribution: the Monte Carlo ones land on its atoms or between neighbouring ones.
  std::sort(exact_delta.begin(), exact_delta.end());
  EXPECT_NEAR(c.delta.ci_low, Percentile(exact_delta, 2.5), 0.2);
  EXPECT_NEAR(c.delta.ci_high, Percentile(exact_delta, 97.5), 0.2);
  EXPECT_GE(c.delta.ci_low, exact_delta.front());
  EXPECT_LE(c.delta.ci_high, exact_delta.back());
  std::sort(exact_wins.begin(), exact_wins.end());
  EXPECT_NEAR(c.p_improve_low, Percentile(exact_wins, 2.5), 0.05);

  // Reproducible from stats.bootstrap_seed.
  const RunsComparison again = CompareRuns(baseline, method, kOptions);
  EXPECT_EQ(again.delta.ci_low, c.delta.ci_low);
  EXPECT_EQ(again.delta.ci_high, c.delta.ci_high);
  EXPECT_EQ(again.p_improve_low, c.p_improve_low);
}

// The same two models flown two ways (w/o VS against TSRL): run r against run r. By hand,
// a = {10, 20}, {30, 40}; b = {11, 22}, {29, 45}: run differences 1.5 and 2, Δ = 1.75; runs
// alone: popvar(1.5, 2) / 2 = 1/32; episodes alone: per-episode Δ 0 and 3.5, popvar 49/16 / 2
// = 49/32; share (1/32) / (50/32) = 0.02. p_improve: run 0 wins both, run 1 one of two: 3/4.
// Drawn as independent models instead, the runs' own spread (15 against 35) would swamp it.
TEST(CompareRuns, TheSameRunsAreDrawnTogether) {
  const RunProfits a = {{10, 20}, {30, 40}};
  const RunProfits b = {{11, 22}, {29, 45}};
  const RunsComparison same = CompareRuns(a, b, kOptions, RunPairing::kSameRuns);
  EXPECT_DOUBLE_EQ(same.delta.delta, 1.75);
  EXPECT_NEAR(same.train_share, 0.02, 1e-12);
  EXPECT_DOUBLE_EQ(same.p_improve, 0.75);
  const RunsComparison apart = CompareRuns(a, b, kOptions);
  EXPECT_DOUBLE_EQ(apart.delta.delta, 1.75);
  EXPECT_GT(apart.train_share, 0.98);
  EXPECT_DOUBLE_EQ(apart.p_improve, (2 + 1 + 0 + 2) / 8.0);  // run 1 of b also against run 0 of a
  EXPECT_LT(same.delta.ci_high - same.delta.ci_low, apart.delta.ci_high - apart.delta.ci_low);
  // Every draw takes both sides' run r: Δ* stays within the per-run, per-episode differences.
  EXPECT_GE(same.delta.ci_low, -1);
  EXPECT_LE(same.delta.ci_high, 5);
  EXPECT_THROW(CompareRuns(a, {b[0]}, kOptions, RunPairing::kSameRuns), std::invalid_argument);
}

// One draw by hand: run 1 twice and episode 1 three times: Δ* = 24 - 20 = 4, run 1 beats the
// baseline there: p* = 1. Run 0 twice on episode 1: a tie, Δ* = 0, p* = 1/2.
TEST(CompareRuns, ResampledCountsEachDrawItsMultiplicity) {
  const RunProfits baseline = {{10, 20, 30}};
  const RunProfits method = {{12, 20, 31}, {13, 24, 33}};
  ResampledStats s = Resampled(baseline, method, {1}, {0, 2}, {0, 3, 0});
  EXPECT_DOUBLE_EQ(s.delta, 4);
  EXPECT_DOUBLE_EQ(s.p_improve, 1);
  s = Resampled(baseline, method, {1}, {2, 0}, {0, 3, 0});
  EXPECT_DOUBLE_EQ(s.delta, 0);
  EXPECT_DOUBLE_EQ(s.p_improve, 0.5);
  // Both runs, episodes 0 and 2 (2 and 1 times): run 0 gives (2*2 + 1)/3, run 1 (2*3 + 3)/3.
  s = Resampled(baseline, method, {1}, {1, 1}, {2, 0, 1});
  EXPECT_NEAR(s.delta, (5.0 / 3 + 9.0 / 3) / 2, 1e-12);
}

// One run a side: the interval is the paired t one (the table says so), p_improve is still
// bootstrapped over the episodes, and the training seed's share is unknown.
TEST(CompareRuns, OneRunEachIsThePairedTInterval) {
  const RunProfits a = {{0, 0, 0}};
  const RunProfits b = {{0, 3, 6}};
  const RunsComparison c = CompareRuns(a, b, kOptions);
  EXPECT_FALSE(c.bootstrapped);
  const PairedDelta t = ComparePaired(a[0], b[0]);
  EXPECT_DOUBLE_EQ(c.delta.delta, 3);
  EXPECT_DOUBLE_EQ(c.delta.ci_low, t.ci_low);
  EXPECT_DOUBLE_EQ(c.delta.ci_high, t.ci_high);
  EXPECT_NEAR(c.delta.ci_high - 3, 4.303 * std::sqrt(3.0), 1e-9);  // s = 3, n = 3
  EXPECT_NEAR(c.p_improve, 2.5 / 3, 1e-12);                        // a tie, two wins
  EXPECT_LE(c.p_improve_low, c.p_improve);
  EXPECT_GE(c.p_improve_high, c.p_improve);
  EXPECT_TRUE(std::isnan(c.train_share));
  // One repetition or a thousand: the one-run interval is the paired t one all the same.
  const RunsComparison one_rep = CompareRuns(a, b, {1, 0});
  EXPECT_DOUBLE_EQ(one_rep.delta.ci_low, t.ci_low);
  EXPECT_DOUBLE_EQ(one_rep.delta.ci_high, t.ci_high);
}

// Identical runs carry no training-seed variance: the share is 0 and the interval is what the
// episodes alone give.
TEST(CompareRuns, IdenticalRunsHaveNoTrainingShare) {
  const RunProfits a = {{10, 20, 30, 40}};
  const RunProfits b = {{12, 19, 35, 41}, {12, 19, 35, 41}, {12, 19, 35, 41}};
  const RunsComparison c = CompareRuns(a, b, kOptions);
  EXPECT_TRUE(c.bootstrapped);
  EXPECT_DOUBLE_EQ(c.train_share, 0);
  const RunsComparison single = CompareRuns(a, {b[0]}, kOptions);
  EXPECT_DOUBLE_EQ(single.delta.delta, c.delta.delta);
  EXPECT_LT(c.delta.ci_low, c.delta.delta);
  EXPECT_GT(c.delta.ci_high, c.delta.delta);
  // Per-episode differences 2, -1, 5, 1: Δ* lies between -1 and 5.
  EXPECT_GE(c.delta.ci_low, -1);
  EXPECT_LE(c.delta.ci_high, 5);
}

// p_improve against a direct enumeration of every (run of a, run of b, episode) triple.
TEST(CompareRuns, ProbabilityOfImprovementEnumerates) {
  const RunProfits a = {{5, 7, 9}, {6, 6, 10}};
  const RunProfits b = {{6, 7, 8}, {4, 9, 12}, {5, 5, 5}};
  double wins = 0;
  for (const auto& ra : a)
    for (const auto& rb : b)
      for (size_t e = 0; e < 3; ++e) wins += rb[e] > ra[e] ? 1 : rb[e] == ra[e] ? 0.5 : 0;
  const RunsComparison c = CompareRuns(a, b, kOptions);
  EXPECT_NEAR(c.p_improve, wins / 18, 1e-12);
  EXPECT_EQ(c.runs_a, 2);
  EXPECT_EQ(c.runs_b, 3);
}

TEST(CompareRuns, RefusesRaggedRuns) {
  EXPECT_THROW(CompareRuns({{1, 2}}, {{1, 2}, {3}}, kOptions), std::invalid_argument);
  EXPECT_THROW(CompareRuns({}, {{1}}, kOptions), std::invalid_argument);
}

// scipy.stats.trim_mean(x, 0.25): floor(n/4) values dropped at each end.
TEST(InterquartileMean, TrimsAQuarterAtEachEnd) {
  EXPECT_DOUBLE_EQ(InterquartileMean({8, 1, 7, 2, 6, 3, 5, 4}), 4.5);  // mean of 3..6
  EXPECT_DOUBLE_EQ(InterquartileMean({1, 2, 3, 4, 100}), 3);           // 1 and 100 dropped
  EXPECT_DOUBLE_EQ(InterquartileMean({1, 2, 9}), 4);                   // too few to trim
  EXPECT_DOUBLE_EQ(InterquartileMean({}), 0);
}

TEST(BetweenRunStd, IsTheSampleStdOfTheRunMeans) {
  EXPECT_TRUE(std::isnan(BetweenRunStd({{1, 2, 3}})));
  // Run means 2 and 4: sample std sqrt(2).
  EXPECT_DOUBLE_EQ(BetweenRunStd({{1, 2, 3}, {4, 4, 4}}), std::sqrt(2.0));
}

}  // namespace
}  // namespace tsrl
