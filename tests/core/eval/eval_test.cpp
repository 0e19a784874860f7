#include "core/eval/eval.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <optional>

#include "core/eval/paired.h"
#include "core/eval/tables.h"
#include "core/sim/coverage.h"
#include "core/util/error.h"
#include "core/util/progress.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;

class EvalOnSyntheticCity : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    city_ = new testing::TempDir;
    testing::MakeSyntheticCity(city_->path(), 15, "hangzhou");  // 11 train, 2 val, 2 test days
  }
  static void TearDownTestSuite() { delete city_; }

  EvalOptions Options(const std::string& out, int threads) {
    Progress::SetQuiet(true);
    EvalOptions o;
    o.data_dir = city_->path();
    o.baselines = {"Random", "sfg", "DFG"};
    o.uavs = {10, 20};
    o.seeds = {0, 1};
    o.out_dir = out;
    o.threads = threads;
    o.config = LoadConfigOver(city_->File("config.yaml"), {}, {});
    o.run.command = "eval";
    return o;
  }
  static testing::TempDir* city_;
};
testing::TempDir* EvalOnSyntheticCity::city_ = nullptr;

TEST_F(EvalOnSyntheticCity, WritesTheSpecTablesAndTheyAreIdenticalForAnyWorkerCount) {
  testing::TempDir a, b;
  EvalResult one = RunEval(Options(a.path(), 1));
  EvalResult two = RunEval(Options(b.path(), 2));
  ASSERT_EQ(one.results.size(), 3u * 2 * 2 * 2);  // methods x fleets x test days x seeds
  auto rows_a = testing::ReadCsvRows(a.File("results.csv"));
  auto rows_b = testing::ReadCsvRows(b.File("results.csv"));
  ASSERT_EQ(rows_a.size(), rows_b.size());
  EXPECT_EQ(rows_a[0], (std::vector<std::string>{"city",
                                                 "synthetic",
                                                 "method",
                                                 "uavs",
                                                 "date",
                                                 "seed",
                                                 "train_seed",
                                                 "profit",
                                                 "sensing_profit",
                                                 "delivery_profit",
                                                 "energy_cost",
                                                 "orders_total",
                                                 "orders_done",
                                                 "orders_late",
                                                 "orders_unserved",
                                                 "sensing_total",
                                                 "sensing_done",
                                                 "sensing_expired",
                                                 "energy_kj",
                                                 "upper_bound",
                                                 "decision_ms_p50",
                                                 "decision_ms_p99",
                                                 "speed"}));
  for (size_t r = 1; r < rows_a.size(); ++r)
    for (size_t c = 0; c < 20; ++c)
      EXPECT_EQ(rows_a[r][c], rows_b[r][c]) << "row " << r << " col " << c;
  auto summary = testing::ReadCsvRows(a.File("summary.csv"));
  EXPECT_EQ(summary[0], (std::vector<std::string>{"city",
                                                  "synthetic",
                                                  "method",
                                                  "uavs",
                                                  "profit_mean",
                                                  "profit_std",
                                                  "delta_vs_best_baseline",
                                                  "delta_ci_low",
                                                  "delta_ci_high",
                                                  "decision_ms",
                                                  "profit_over_ub",
                                                  "days",
                                                  "seeds",
                                                  "runs",
                                                  "train_std",
                                                  "profit_iqm",
                                                  "p_improve",
                                                  "p_improve_low",
                                                  "p_improve_high",
                                                  "delta_interval",
                                                  "train_share",
                                                  "speed",
                                                  "reference",
                                                  "delta_vs_reference",
                                                  "reference_ci_low",
                                                  "reference_ci_high"}));
  EXPECT_EQ(summary.size(), 1u + 3 * 2);
  EXPECT_EQ(summary[1][0], "hangzhou");
  EXPECT_EQ(summary[1][1], "true");
  EXPECT_EQ(summary[1][11], "2");
  EXPECT_EQ(summary[1][12], "2");
  EXPECT_THAT(one.table, HasSubstr("uavs=10"));
  EXPECT_THAT(testing::ReadText(a.File("manifest.yaml")), HasSubstr("status: complete"));
}

// docs/formats.md §7: the profit in results.csv is recomputable from the trace alone.
TEST_F(EvalOnSyntheticCity, ProfitIsRecomputableFromTheTrace) {
  testing::TempDir out, trace;
  EvalOptions o = Options(out.path(), 2);
  o.baselines = {"SFG"};
  o.uavs = {10};
  o.trace_dir = trace.path();
  EvalResult r = RunEval(o);
  const Config& c = o.config;
  CoverageGrid grid(c.coverage, c.city.bbox, c.episode.end_min - c.episode.start_min);
  std::map<std::string, double> energy;
  std::map<std::string, int> delivered;
  std::map<std::string, std::vector<int>> cells;
  auto steps = testing::ReadCsvRows(trace.File("SFG_u10/steps.csv"));
  ASSERT_EQ(steps[0][14], "energy_j");
  ASSERT_EQ(steps.size(), 1u + 2 * 2 * 192 * 10);  // days x seeds x steps x uavs
  for (size_t k = 1; k < steps.size(); ++k)
    energy[steps[k][0] + "/" + steps[k][1]] += std::stod(steps[k][14]);
  auto events = testing::ReadCsvRows(trace.File("SFG_u10/events.csv"));
  for (size_t k = 1; k < events.size(); ++k) {
    std::string key = events[k][0] + "/" + events[k][1];
    if (events[k][4] == "order_delivered") ++delivered[key];
    if (events[k][4] == "sensing_done")
      cells[key].push_back(grid.Cell({std::stod(events[k][9]), std::stod(events[k][10])},
                                     std::stod(events[k][2]) - c.episode.start_min));
  }
  ASSERT_EQ(r.results.size(), 4u);
  for (const auto& row : r.results) {
    std::string key = row.date + "/" + std::to_string(row.seed);
    double profit = c.objective.w_z * grid.PhiOfCells(cells[key]) +
                    c.objective.w_o * delivered[key] - c.objective.w_e * energy[key];
    EXPECT_NEAR(profit, row.profit, 1e-3) << key;
    EXPECT_EQ(delivered[key], row.orders_done);
    EXPECT_EQ(static_cast<int>(cells[key].size()), row.sensing_done);
  }
}

TEST_F(EvalOnSyntheticCity, BadRequestsAreUsageErrors) {
  testing::TempDir out;
  EvalOptions o = Options(out.path(), 1);
  o.baselines = {"Greedy"};
  EXPECT_THROW(RunEval(o), UsageError);
  o.baselines = {"TSRL-not-registered"};
  EXPECT_THROW(RunEval(o), UsageError);
  o = Options(out.path(), 1);
  o.split = DaySplit::kVal;
  o.days = 1;
  EXPECT_EQ(RunEval(o).results.size(), 3u * 2 * 1 * 2);
  o.model_dirs = {out.path()};  // no model.yaml
  EXPECT_THROW(RunEval(o), UsageError);
}

TEST(Summarise, DeltaIsAgainstTheBestBaselineAndStdIsOverDaysAndSeeds) {
  auto row = [](std::string method, bool baseline, double profit, std::string date) {
    ResultRow r;
    r.city = "c";
    r.method = method;
    r.baseline = baseline;
    r.uavs = 20;
    r.date = date;
    r.profit = profit;
    r.upper_bound = 2 * profit;
    r.decision_ms = {1, 2, 3};
    return r;
  };
  std::vector<ResultRow> rows = {row("A", true, 100, "d1"),  row("A", true, 300, "d2"),
                                 row("B", true, 100, "d1"),  row("B", true, 100, "d2"),
                                 row("T", false, 250, "d1"), row("T", false, 250, "d2")};
  auto s = Summarise(rows);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].profit_mean, 200);
  EXPECT_EQ(s[0].profit_std, 100);  // population std of {100, 300}
  EXPECT_FALSE(s[0].has_delta);     // A is the best baseline
  EXPECT_TRUE(s[1].has_delta);
  EXPECT_DOUBLE_EQ(s[1].delta_vs_best_baseline, -0.5);
  EXPECT_DOUBLE_EQ(s[2].delta_vs_best_baseline, 0.25);
  // T - A per day: +150, -50; mean 50, sd 141.42, se 100, t(1) = 12.706: 50 +- 1270.6 cents,
  // relative to A's 200: [-6.103, +6.603]. Two wildly different days prove nothing.
  EXPECT_NEAR(s[2].delta_ci_low, -6.103, 1e-3);
  EXPECT_NEAR(s[2].delta_ci_high, 6.603, 1e-3);
  EXPECT_FALSE(s[2].delta_significant);
  EXPECT_DOUBLE_EQ(s[2].profit_over_ub, 0.5);
  EXPECT_EQ(s[2].decision_ms, 2);
  EXPECT_EQ(s[2].days, 2);
  EXPECT_THAT(SummaryCsv(s), HasSubstr("c,false,A,20,200.0000,100.0000,,,,2.00000,0.500000,2,1"));
  EXPECT_THAT(SummaryCsv(s),
              HasSubstr("c,false,T,20,250.0000,0.0000,0.250000,-6.103000,6.603000,"));
}

TEST(Summarise, DeltaPairsEpisodesByDayAndSeedAndMarksSignificance) {
  auto row = [](std::string method, bool baseline, double profit, std::string date, uint64_t seed) {
    ResultRow r;
    r.city = "c";
    r.method = method;
    r.baseline = baseline;
    r.uavs = 20;
    r.date = date;
    r.seed = seed;
    r.profit = profit;
    return r;
  };
  // The rows come in another order for each method: pairing is by (date, seed), not position.
  std::vector<ResultRow> rows = {row("A", true, 10, "d1", 0),  row("A", true, 20, "d1", 1),
                                 row("A", true, 30, "d2", 0),  row("A", true, 40, "d2", 1),
                                 row("T", false, 44, "d2", 1), row("T", false, 33, "d2", 0),
                                 row("T", false, 21, "d1", 1), row("T", false, 12, "d1", 0)};
  auto s = Summarise(rows);
  ASSERT_EQ(s.size(), 2u);
  // Differences 2, 1, 3, 4: mean 2.5 of A's 25 = +10 %; sd 1.291, se 0.6455, t(3) = 3.182.
  EXPECT_DOUBLE_EQ(s[1].delta_vs_best_baseline, 0.1);
  EXPECT_NEAR(s[1].delta_ci_low, (2.5 - 3.182 * 0.645497) / 25, 1e-6);
  EXPECT_NEAR(s[1].delta_ci_high, (2.5 + 3.182 * 0.645497) / 25, 1e-6);
  EXPECT_TRUE(s[1].delta_significant);
  EXPECT_THAT(FormatSummaryTable(s), HasSubstr("+10.0%*"));
}

// Two training runs of T against the heuristic A (the case of over_runs_test, by hand):
// run means 21 and 70/3, Δ = 13/6 over A's 20; p_improve 11/12; the training share 147/151.
TEST(Summarise, TrainingRunsAreOneRowWithTheTwoLevelInterval) {
  auto row = [](std::string method, std::optional<uint64_t> train_seed, double profit,
                std::string date) {
    ResultRow r;
    r.city = "c";
    r.method = method;
    r.baseline = !train_seed;
    r.train_seed = train_seed;
    r.uavs = 20;
    r.date = date;
    r.profit = profit;
    return r;
  };
  std::vector<ResultRow> rows = {
      row("A", {}, 10, "d1"), row("A", {}, 20, "d2"), row("A", {}, 30, "d3"), row("T", 0, 12, "d1"),
      row("T", 0, 20, "d2"),  row("T", 0, 31, "d3"),  row("T", 1, 13, "d1"),  row("T", 1, 24, "d2"),
      row("T", 1, 33, "d3"),  row("T", 1, 99, "d4")};  // d4: run 1 only
  auto s = Summarise(rows, {2000, 0});
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].runs, 1);
  EXPECT_FALSE(s[0].trained);
  EXPECT_TRUE(std::isnan(s[0].train_std));
  EXPECT_EQ(s[1].runs, 2);
  EXPECT_TRUE(s[1].trained);
  EXPECT_DOUBLE_EQ(s[1].profit_mean, (21 + (13 + 24 + 33 + 99) / 4.0) / 2);  // runs' means
  // Δ only over the episodes every run of both played (d1-d3).
  EXPECT_TRUE(s[1].delta_bootstrapped);
  EXPECT_NEAR(s[1].delta_vs_best_baseline, 13.0 / 6 / 20, 1e-12);
  EXPECT_NEAR(s[1].p_improve, 11.0 / 12, 1e-12);
  EXPECT_NEAR(s[1].train_share, 147.0 / 151, 1e-12);
  EXPECT_LE(s[1].delta_ci_low, s[1].delta_vs_best_baseline);
  EXPECT_GE(s[1].delta_ci_high, s[1].delta_vs_best_baseline);
  EXPECT_GE(s[1].delta_ci_low, 0);  // Δ* never falls below 0 here (over_runs_test)
  // IQM of the 7 values 12 13 20 24 31 33 99: one dropped at each end, mean of 13..33 = 24.2.
  EXPECT_DOUBLE_EQ(s[1].profit_iqm, (13 + 20 + 24 + 31 + 33) / 5.0);
  const std::string csv = SummaryCsv(s);
  // T's row: ... days 4, seeds 1, runs 2, train_std of the run means 21 and 42.25, the IQM, then
  // p_improve 11/12, its interval, the interval's kind and the training share 147/151.
  EXPECT_THAT(csv, HasSubstr(",4,1,2,15.0260,24.2000,0.916667,"));
  EXPECT_THAT(csv, HasSubstr(",two-level-bootstrap,0.973510,,,,,\n"));
  // A has no Δ, no training runs: the new columns are empty but for runs and the IQM.
  EXPECT_THAT(csv, HasSubstr(",1,,20.0000,,,,,,,,,,\n"));
  EXPECT_THAT(ResultsCsv(rows), HasSubstr(",d1,0,,10.0000,"));   // a heuristic: no train_seed
  EXPECT_THAT(ResultsCsv(rows), HasSubstr(",d1,0,1,13.0000,"));  // T's run 1
  EXPECT_THAT(FormatSummaryTable(s),
              HasSubstr("share of each Δ's variance, by fleet size): T 2 runs (97 %); their Δ "
                        "intervals are a two-level paired bootstrap"));
  // Identical tables from the same bootstrap seed.
  EXPECT_EQ(SummaryCsv(Summarise(rows, {2000, 0})), csv);
  // runs.csv: each run alone against A, paired t: differences 2, 0, 1 and 3, 4, 3.
  const auto runs = SummariseRuns(rows);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].train_seed, 0u);
  EXPECT_EQ(runs[1].train_seed, 1u);
  EXPECT_DOUBLE_EQ(runs[0].delta_vs_best_baseline, 1.0 / 20);
  EXPECT_DOUBLE_EQ(runs[1].delta_vs_best_baseline, 10.0 / 3 / 20);
  EXPECT_DOUBLE_EQ(runs[1].profit_mean, (13 + 24 + 33 + 99) / 4.0);
  EXPECT_THAT(RunsCsv(runs), HasSubstr("c,false,T,20,1,42.2500,"));
}

// One training run: today's paired t interval, and the table says it does not cover the seed.
TEST(Summarise, OneTrainingRunSaysItsIntervalIsOverEpisodesOnly) {
  std::vector<ResultRow> rows(4);
  for (int k = 0; k < 4; ++k) {
    rows[k].city = "c";
    rows[k].uavs = 20;
    rows[k].date = "d" + std::to_string(k % 2);
    rows[k].method = k < 2 ? "A" : "T";
    rows[k].baseline = k < 2;
    if (k >= 2) rows[k].train_seed = 4;
    rows[k].profit = 10 + k * k;
  }
  auto s = Summarise(rows);
  EXPECT_FALSE(s[1].delta_bootstrapped);
  EXPECT_TRUE(std::isnan(s[1].train_share));
  EXPECT_THAT(SummaryCsv(s), HasSubstr(",paired-t,,,,,,\n"));
  EXPECT_THAT(FormatSummaryTable(s), HasSubstr("one training run of T: their Δ intervals cover "
                                               "the episodes, not the training seed"));
}

// The second reference: every row against SFG flown by its own speed controller, paired over
// the episodes both played, whatever the best baseline is.
TEST(Summarise, EveryRowIsAlsoComparedWithTheReferenceAtItsOwnSpeed) {
  std::vector<ResultRow> rows;
  auto add = [&](const std::string& method, const std::string& speed, bool baseline,
                 std::vector<double> profits) {
    for (size_t k = 0; k < profits.size(); ++k) {
      ResultRow r;
      r.city = "c";
      r.uavs = 20;
      r.date = "d" + std::to_string(k);
      r.method = method;
      r.speed = speed;
      r.baseline = baseline;
      r.profit = profits[k];
      rows.push_back(r);
    }
  };
  add("SFG", "max", true, {100, 110, 120});
  add("DFG", "max", true, {130, 140, 150});  // the best baseline
  add("SFG+learned", "learned", true, {90, 95, 100});
  add("Rollout", "max", false, {102, 114, 126});           // +2, +4, +6 over SFG
  add("Rollout+learned", "learned", false, {99, 95, 91});  // +9, 0, -9 over SFG+learned
  const auto s = Summarise(rows, {}, "SFG");
  ASSERT_EQ(s.size(), 5u);
  EXPECT_FALSE(s[0].has_reference_delta);  // SFG itself
  EXPECT_FALSE(s[2].has_reference_delta);  // SFG+learned: the reference at its speed
  // Rollout: d = 2, 4, 6, mean 4 over SFG's mean 110, sd 2, t(2) = 4.303.
  EXPECT_TRUE(s[3].has_reference_delta);
  EXPECT_NEAR(s[3].delta_vs_reference, 4.0 / 110, 1e-12);
  EXPECT_NEAR(s[3].reference_ci_low, (4 - 4.303 * 2 / std::sqrt(3.0)) / 110, 1e-12);
  EXPECT_NEAR(s[3].reference_ci_high, (4 + 4.303 * 2 / std::sqrt(3.0)) / 110, 1e-12);
  // ... while its Δ against the best baseline is against DFG.
  EXPECT_NEAR(s[3].delta_vs_best_baseline, (114.0 - 140) / 140, 1e-12);
  // Rollout+learned against SFG+learned (mean 95): d = 9, 0, -9, mean 0.
  EXPECT_NEAR(s[4].delta_vs_reference, 0, 1e-12);
  EXPECT_NEAR(s[4].reference_ci_high, 4.303 * 9 / std::sqrt(3.0) / 95, 1e-12);
  EXPECT_THAT(SummaryCsv(s), HasSubstr(",max,SFG,0.036364,"));
  // No reference: the columns stay empty.
  EXPECT_FALSE(Summarise(rows, {}, "")[3].has_reference_delta);
}

TEST(PairedDelta, StudentsTGoesToTheNormalQuantile) {
  EXPECT_DOUBLE_EQ(StudentT975(1), 12.706);
  EXPECT_DOUBLE_EQ(StudentT975(29), 2.045);
  EXPECT_NEAR(StudentT975(60), 2.000, 1e-3);
  EXPECT_NEAR(StudentT975(120), 1.980, 1e-3);
  EXPECT_NEAR(StudentT975(100000), 1.960, 1e-3);
}

TEST(Percentile, InterpolatesLikeNumpy) {
  EXPECT_EQ(Percentile({}, 50), 0);
  EXPECT_EQ(Percentile({3, 1, 2}, 50), 2);
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4}, 50), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({0, 10}, 99), 9.9);
}

}  // namespace
}  // namespace tsrl
