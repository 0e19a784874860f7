// tsrl sweep end to end on a tiny city with an evaluation-only spec (no training, so it runs in
// seconds): cells as separate processes, sweep.csv, resuming a killed or failed sweep, the
// Slurm script, and the errors a user gets.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "core/config/run_folder.h"
#include "core/eval/paired.h"
#include "core/util/atomic_file.h"
#include "core/util/strings.h"
#include "core/util/subprocess.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

class CliSweep : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::MakeSyntheticCity(
        city_.path(), 6, "hangzhou",
        {"uav.count=3", "sensing.count=4", "episode.end=10:00", "data.orders_per_day=60"});
    spec_ = dir_.File("spec.yaml");
    testing::WriteText(spec_, "data: " + city_.path() +
                                  "\nstages:\n  eval: {baseline: SFG, uavs: 3, split: val}\n"
                                  "seeds: [0, 1]\ngrid:\n  sensing.count: [2, 4]\n"
                                  "  sim.K: [3, 5]\n");
    out_ = dir_.File("sweep");
  }

  testing::TempDir city_, dir_;
  std::string spec_, out_;
};

// The summary.csv row of a cell's method, as the sweep copies it.
std::vector<std::string> SummaryRow(const std::string& path) {
  auto rows = testing::ReadCsvRows(path);
  EXPECT_EQ(rows.size(), 2u) << path;
  return rows.size() > 1 ? rows[1] : std::vector<std::string>{};
}

TEST_F(CliSweep, RunsEveryCellAndCollectsTheirSummaries) {
  auto r = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--jobs", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("4 cells: 0 complete, 4 to run, 2 at a time"));
  EXPECT_THAT(r.err, HasSubstr("cell-0003 done"));
  auto rows = testing::ReadCsvRows(out_ + "/sweep.csv");
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0][0], "cell");
  EXPECT_EQ(rows[0][1], "sensing.count");
  EXPECT_EQ(rows[0][2], "sim.K");
  EXPECT_EQ(rows[0][5], "uavs");
  EXPECT_EQ(rows[0][6], "profit_mean");
  EXPECT_EQ(rows[3][0], "cell-0002");
  EXPECT_EQ(rows[3][1], "4");
  EXPECT_EQ(rows[3][2], "3");
  // Each row is its cell's own evaluation, and the cell ran with its point's values: the same
  // numbers as a plain `tsrl eval` with those --sets.
  const std::vector<std::string> cell2 = SummaryRow(out_ + "/cell-0002/eval/summary.csv");
  EXPECT_EQ(rows[3][6], cell2[4]);
  testing::TempDir plain;
  auto e = testing::RunTsrl({"eval", "--data", city_.path(), "--baseline", "SFG", "--uavs", "3",
                             "--split", "val", "--seeds", "0,1", "--set", "sensing.count=4",
                             "--set", "sim.K=3", "--out", plain.path()});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_EQ(SummaryRow(plain.File("summary.csv"))[4], rows[3][6]);
  EXPECT_NE(rows[1][6], rows[3][6]);  // the grid changes the results
  EXPECT_THAT(testing::ReadText(out_ + "/cell-0002/point.yaml"), HasSubstr("sensing.count: 4"));
  EXPECT_THAT(testing::ReadText(out_ + "/cell-0002/manifest.yaml"), HasSubstr("status: complete"));
  EXPECT_THAT(testing::ReadText(out_ + "/cell-0002/cell.log"), HasSubstr("eval"));

  // A rerun finds every cell complete and rebuilds the same table.
  const std::string before = testing::ReadText(out_ + "/sweep.csv");
  auto again = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(again.err, HasSubstr("4 cells: 4 complete, 0 to run"));
  EXPECT_EQ(testing::ReadText(out_ + "/sweep.csv"), before);
  auto collect = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--collect"});
  ASSERT_EQ(collect.exit_code, 0) << collect.err;
  EXPECT_THAT(collect.out, HasSubstr("4 rows from 4 of 4 cells"));

  // Another spec into the same folder is refused; so is a cell the sweep does not have.
  testing::WriteText(dir_.File("other.yaml"),
                     "data: " + city_.path() + "\nstages:\n  eval: {baseline: DFG}\n");
  auto other = testing::RunTsrl({"sweep", "--spec", dir_.File("other.yaml"), "--out", out_});
  EXPECT_EQ(other.exit_code, 2);
  EXPECT_THAT(other.err, HasSubstr("holds a sweep of another spec"));
  auto cell = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--cell", "9"});
  EXPECT_EQ(cell.exit_code, 2);
  EXPECT_THAT(cell.err, HasSubstr("--cell 9: the sweep has 4 cell(s), so --cell takes 0 to 3"));
}

// The column named `name` of a CSV's header row.
size_t ColumnOf(const std::vector<std::string>& header, const std::string& name) {
  const auto it = std::find(header.begin(), header.end(), name);
  EXPECT_NE(it, header.end()) << name;
  return size_t(it - header.begin());
}

// A cell's per-episode profits of one method, keyed "date/seed".
std::map<std::string, double> EpisodeProfits(const std::string& results,
                                             const std::string& method) {
  const auto rows = testing::ReadCsvRows(results);
  const size_t m = ColumnOf(rows[0], "method"), d = ColumnOf(rows[0], "date"),
               s = ColumnOf(rows[0], "seed"), p = ColumnOf(rows[0], "profit");
  std::map<std::string, double> out;
  for (size_t r = 1; r < rows.size(); ++r)
    if (rows[r][m] == method) out[rows[r][d] + "/" + rows[r][s]] = std::stod(rows[r][p]);
  return out;
}

// The cell that runs the city's own config (sensing.count 4 as the city has it, sim.K 5 as the
// preset has it) is the base: every other row carries its paired Δ against the same method
// there, so a sweep says whether moving a key away from its default helps.
TEST_F(CliSweep, EveryRowCarriesItsPairedDeltaAgainstTheBaseCell) {
  auto r = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--jobs", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = testing::ReadCsvRows(out_ + "/sweep.csv");
  ASSERT_EQ(rows.size(), 5u);
  const size_t base = ColumnOf(rows[0], "base_cell"),
               delta = ColumnOf(rows[0], "delta_vs_base_cell"),
               low = ColumnOf(rows[0], "base_cell_ci_low"),
               high = ColumnOf(rows[0], "base_cell_ci_high"),
               p_improve = ColumnOf(rows[0], "base_cell_p_improve");
  for (size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), rows[0].size()) << "row " << i << " is not as wide as the header";
    EXPECT_EQ(rows[i][base], "cell-0003") << i;
  }
  EXPECT_EQ(rows[4][delta], "");  // the base cell's own row
  EXPECT_THAT(r.out, HasSubstr("vs cell-0003 (the base cell)"));
  EXPECT_THAT(r.out, HasSubstr("(base)"));

  // cell-0002 (sim.K 3) against cell-0003 by hand: mean of the per-episode differences over the
  // base's mean, ± t(n−1)·sd/√n; P↑ the share of episodes where cell-0002 earns more.
  const auto a = EpisodeProfits(out_ + "/cell-0003/eval/results.csv", "SFG");
  const auto b = EpisodeProfits(out_ + "/cell-0002/eval/results.csv", "SFG");
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GE(a.size(), 2u);
  double sum_a = 0, sum_d = 0, wins = 0;
  std::vector<double> d;
  for (const auto& [episode, profit] : a) {
    ASSERT_TRUE(b.count(episode)) << episode;
    d.push_back(b.at(episode) - profit);
    sum_a += profit;
    sum_d += d.back();
    wins += d.back() > 0 ? 1 : d.back() == 0 ? 0.5 : 0;
  }
  const double n = double(d.size()), mean_a = sum_a / n, mean_d = sum_d / n;
  double ss = 0;
  for (double x : d) ss += (x - mean_d) * (x - mean_d);
  const double half = StudentT975(int(n) - 1) * std::sqrt(ss / (n - 1)) / std::sqrt(n);
  ASSERT_NE(mean_d, 0) << "sim.K should change SFG's profit here";
  EXPECT_NEAR(std::stod(rows[3][delta]), mean_d / mean_a, 1e-6);
  EXPECT_NEAR(std::stod(rows[3][low]), (mean_d - half) / mean_a, 1e-6);
  EXPECT_NEAR(std::stod(rows[3][high]), (mean_d + half) / mean_a, 1e-6);
  EXPECT_NEAR(std::stod(rows[3][p_improve]), wins / n, 1e-6);
  // One run a side: the training seed's share of the variance cannot be estimated.
  EXPECT_EQ(rows[3][ColumnOf(rows[0], "base_cell_train_share")], "");

  // A cell whose results.csv is gone keeps its summary's row, without a Δ, and the collect says
  // which file it could not read.
  std::filesystem::remove(out_ + "/cell-0001/eval/results.csv");
  auto collect = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--collect"});
  ASSERT_EQ(collect.exit_code, 0) << collect.err;
  EXPECT_THAT(collect.err, HasSubstr("cell-0001/eval/results.csv"));
  EXPECT_THAT(collect.err, HasSubstr("1 row(s) of sweep.csv have no Δ against the base cell"));
  const auto partial = testing::ReadCsvRows(out_ + "/sweep.csv");
  ASSERT_EQ(partial.size(), 5u);
  EXPECT_EQ(partial[2][delta], "");
  EXPECT_EQ(partial[3][delta], rows[3][delta]);

  // A grid without the config's own values has no base cell: the columns stay empty.
  testing::WriteText(dir_.File("no-base.yaml"),
                     "data: " + city_.path() +
                         "\nstages:\n  eval: {baseline: SFG, uavs: 3, split: val}\n"
                         "seeds: [0, 1]\ngrid:\n  sim.K: [3, 7]\n");
  auto other = testing::RunTsrl(
      {"sweep", "--spec", dir_.File("no-base.yaml"), "--out", dir_.File("no-base")});
  ASSERT_EQ(other.exit_code, 0) << other.err;
  const auto plain = testing::ReadCsvRows(dir_.File("no-base") + "/sweep.csv");
  ASSERT_EQ(plain.size(), 3u);
  EXPECT_EQ(plain[1][ColumnOf(plain[0], "base_cell")], "");
  EXPECT_EQ(plain[2][ColumnOf(plain[0], "delta_vs_base_cell")], "");
  EXPECT_THAT(other.err, Not(HasSubstr("base cell")));
}

TEST_F(CliSweep, AFailingCellDoesNotStopTheOthersAndARerunRetriesIt) {
  auto r = testing::RunTsrlWithEnv({"TSRL_FAULT_INJECT=write-fail:cell-0001"},
                                   {"sweep", "--spec", spec_, "--out", out_, "--jobs", "2"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("cell-0001 failed"));
  EXPECT_THAT(r.err, HasSubstr("1 cell(s) failed: cell-0001"));
  EXPECT_EQ(testing::ReadCsvRows(out_ + "/sweep.csv").size(), 4u);  // the three that finished
  auto retry = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_});
  ASSERT_EQ(retry.exit_code, 0) << retry.err;
  EXPECT_THAT(retry.err, HasSubstr("4 cells: 3 complete, 1 to run"));
  EXPECT_EQ(testing::ReadCsvRows(out_ + "/sweep.csv").size(), 5u);
}

TEST_F(CliSweep, EmitsOneSlurmArrayTaskPerUnfinishedCell) {
  auto cell = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--cell", "2"});
  ASSERT_EQ(cell.exit_code, 0) << cell.err;
  auto emit =
      testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--emit", "slurm", "--partition",
                        "short", "--time", "01:00:00", "--max-parallel", "2"});
  ASSERT_EQ(emit.exit_code, 0) << emit.err;
  const std::string script = testing::ReadText(out_ + "/sweep.sbatch");
  EXPECT_THAT(script, HasSubstr("#SBATCH --array=0,1,3%2\n"));
  EXPECT_THAT(script, HasSubstr("#SBATCH --cpus-per-task=1\n"));
  EXPECT_THAT(script, HasSubstr("#SBATCH --partition=short\n"));
  EXPECT_THAT(script, HasSubstr("#SBATCH --time=01:00:00\n"));
  EXPECT_THAT(script, HasSubstr("#SBATCH --output=" + out_ + "/cell-%4a/slurm-%A_%a.log\n"));
  EXPECT_THAT(script, HasSubstr("sweep --spec " + spec_));
  EXPECT_THAT(script, HasSubstr("--cell \"$SLURM_ARRAY_TASK_ID\""));
  EXPECT_TRUE(FileExists(out_ + "/cell-0003"));  // Slurm writes the task's log there
  auto bad = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--emit", "pbs"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("only 'slurm'"));
  auto both =
      testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--collect", "--cell", "1"});
  EXPECT_EQ(both.exit_code, 2);
  auto collect = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--collect"});
  EXPECT_EQ(collect.exit_code, 1);  // a table with cells missing is not the sweep's table
  EXPECT_THAT(collect.out, HasSubstr("from 1 of 4 cells"));
  EXPECT_THAT(collect.err, HasSubstr("3 of 4 cell(s) are not complete, so sweep.csv lacks them: "
                                     "cell-0000, cell-0001, cell-0003"));
  EXPECT_EQ(testing::ReadCsvRows(out_ + "/sweep.csv").size(), 2u);  // cell 2's row
}

// Whether process `pid` has ended (a zombie not yet waited for).
bool Ended(int pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const size_t paren = text.rfind(')');
  return paren == std::string::npos || text.substr(paren + 2, 1) == "Z";
}

// The sweep runs as `tsrl` with `args` and ends within `seconds`; killed if it does not.
testing::CommandResult RunWithin(double seconds, const std::vector<std::string>& args,
                                 int signal_after_ms = -1) {
  testing::BackgroundTsrl sweep(args);
  if (signal_after_ms >= 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(signal_after_ms));
    sweep.Signal(SIGINT);
  }
  if (!testing::WaitFor(seconds, [&] { return Ended(sweep.pid()); })) {
    sweep.Signal(SIGKILL);
    auto r = sweep.Wait();
    r.exit_code = -1;  // still running: the test fails on it
    return r;
  }
  return sweep.Wait();
}

TEST_F(CliSweep, RefusesABadStageFlagBeforeAnyCellRuns) {
  const std::string head = "data: " + city_.path() + "\nstages:\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"  eval: {baselin: SFG}\n",
       ":3: stage 'eval' has no flag 'baselin'; did you mean "
       "'baseline'?"},
      {"  eval: {baseline: SFG, uavs: abc}\n", ":3: eval --uavs: 'abc'"},
      {"  eval: {baseline: SFG}\ngrid:\n  eval.baseline: [SFG, SFGG]\n",
       ":5: eval --baseline: unknown method 'SFGG'"},
      {"  eval: {baseline: SFG}\ngrid:\n  sim.K: [3]\n  sim.K: [5]\n",
       ":6: grid key 'sim.K' is given twice (first on line 5)"},
  };
  for (const auto& [stages, message] : cases) {
    testing::WriteText(dir_.File("bad.yaml"), head + stages);
    auto r = testing::RunTsrl({"sweep", "--spec", dir_.File("bad.yaml"), "--out", out_});
    EXPECT_EQ(r.exit_code, 2) << stages;
    EXPECT_THAT(r.err, HasSubstr(dir_.File("bad.yaml") + message));
    EXPECT_FALSE(FileExists(out_ + "/cell-0000")) << stages;
  }
}

TEST_F(CliSweep, RefusesAGridAboveTheCellCapAtOnceAndStaysInterruptible) {
  std::string grid = "data: " + city_.path() + "\nstages:\n  eval: {baseline: SFG}\ngrid:\n";
  for (const char* key :
       {"sim.K", "uav.count", "sensing.count", "data.seed", "high.train.seed", "low.train.seed"})
    grid += std::string("  ") + key + ": [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n";
  testing::WriteText(dir_.File("huge.yaml"), grid);
  auto huge = RunWithin(10, {"sweep", "--spec", dir_.File("huge.yaml"), "--out", out_});
  EXPECT_EQ(huge.exit_code, 2) << huge.err;
  EXPECT_THAT(huge.err, HasSubstr("the spec has 1000000 cells"));
  EXPECT_THAT(huge.err, HasSubstr("more than --max-cells 1000"));
  EXPECT_FALSE(FileExists(out_));

  // Allowed, 20000 cells take a minute to check (a SIGINT after 2 s finds tsrl checking them,
  // not starting); the first SIGINT stops that.
  grid = grid.substr(0, grid.find("  data.seed")) + "  data.seed: [";
  for (int i = 1; i <= 20; ++i) grid += (i > 1 ? ", " : "") + std::to_string(i);
  testing::WriteText(dir_.File("large.yaml"), grid + "]\n");
  auto large = RunWithin(
      5, {"sweep", "--spec", dir_.File("large.yaml"), "--out", out_, "--max-cells", "20000"}, 2000);
  EXPECT_EQ(large.exit_code, 130) << large.err;
  EXPECT_THAT(large.err, HasSubstr("interrupted by SIGINT"));
}

// --max-cells is checked as --days is: decimal digits alone, in its range, said by tsrl itself.
TEST_F(CliSweep, MaxCellsIsParsedStrictly) {
  for (const std::string bad : {"abc", "0x10", " 5", "5 ", "0", "1e3", "100000001"}) {
    auto r = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--max-cells", bad});
    EXPECT_EQ(r.exit_code, 2) << bad;
    EXPECT_THAT(r.err, HasSubstr("tsrl sweep: error: --max-cells: expected an integer in [1, "
                                 "100000000], got '" +
                                 bad + "'"));
    EXPECT_FALSE(FileExists(out_)) << bad;
  }
}

TEST_F(CliSweep, CollectRefusesAnotherSpecOrOtherInputs) {
  auto run = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--set", "uav.count=2"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string table = testing::ReadText(out_ + "/sweep.csv");
  // The cells ran with uav.count=2; without the --set they would be labelled as the spec's.
  auto other_set = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--collect"});
  EXPECT_EQ(other_set.exit_code, 2);
  EXPECT_THAT(other_set.err, HasSubstr("was run with other --set (uav.count=2 in its inputs.yaml, "
                                       "none now)"));
  testing::WriteText(dir_.File("other.yaml"), testing::ReadText(spec_) + "# another sweep\n");
  auto other_spec =
      testing::RunTsrl({"sweep", "--spec", dir_.File("other.yaml"), "--out", out_, "--collect"});
  EXPECT_EQ(other_spec.exit_code, 2);
  EXPECT_THAT(other_spec.err, HasSubstr("holds a sweep of another spec"));
  EXPECT_EQ(testing::ReadText(out_ + "/sweep.csv"), table);
  auto same = testing::RunTsrl(
      {"sweep", "--spec", spec_, "--out", out_, "--set", "uav.count=2", "--collect"});
  EXPECT_EQ(same.exit_code, 0) << same.err;
  EXPECT_EQ(testing::ReadText(out_ + "/sweep.csv"), table);

  auto never = testing::RunTsrl({"sweep", "--spec", spec_, "--out", dir_.File("x"), "--collect"});
  EXPECT_EQ(never.exit_code, 2);
  EXPECT_THAT(never.err, HasSubstr("holds no sweep"));
}

TEST_F(CliSweep, CellOutOfRangeNamesTheValidRange) {
  for (const std::string cell : {"4", "-1", "99999999999999999999", "two"}) {
    auto r = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--cell", cell});
    EXPECT_EQ(r.exit_code, 2) << cell;
    EXPECT_THAT(r.err, HasSubstr("--cell " + cell +
                                 ": the sweep has 4 cell(s), so --cell takes "
                                 "0 to 3"));
  }
}

TEST_F(CliSweep, AnInterruptedCellsAdviceIsACommandThatResumesIt) {
  testing::BackgroundTsrl cell({"sweep", "--spec", spec_, "--out", out_, "--cell", "1"},
                               {"TSRL_FAULT_INJECT=stall-episodes:1000"});
  ASSERT_TRUE(testing::WaitFor(20, [&] { return FileExists(out_ + "/cell-0001/eval"); }));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  cell.Signal(SIGINT);
  const auto r = cell.Wait();
  ASSERT_EQ(r.exit_code, 130) << r.err;
  EXPECT_THAT(r.err, HasSubstr("cell-0001 is interrupted in " + out_ + "/cell-0001/eval"));
  const std::string marker = "resume with: ";
  const size_t at = r.err.find(marker);
  ASSERT_NE(at, std::string::npos) << r.err;
  const std::string advice(Trim(r.err.substr(at + marker.size())));
  EXPECT_THAT(advice, Not(HasSubstr("\n")));
  // Followed literally, as a user pastes it into a shell.
  const ChildExit resumed = RunCapturing({"/bin/sh", "-c", advice});
  ASSERT_EQ(resumed.code, 0) << advice << "\n" << resumed.err;
  EXPECT_THAT(testing::ReadText(out_ + "/cell-0001/manifest.yaml"), HasSubstr("status: complete"));
}

// A SIGHUP to a local sweep (its terminal closed) reaches each running cell and its stage as
// SIGHUP, once, and every one of them stops cleanly, as on SIGINT.
TEST_F(CliSweep, ASighupIsForwardedToTheRunningCellsWhichMarkThemselvesInterrupted) {
  testing::BackgroundTsrl sweep({"sweep", "--spec", spec_, "--out", out_, "--jobs", "2"},
                                {"TSRL_FAULT_INJECT=stall-episodes:1000"});
  ASSERT_TRUE(testing::WaitFor(20, [&] {
    return FileExists(out_ + "/cell-0000/eval/.staging/log.txt") &&
           FileExists(out_ + "/cell-0001/eval/.staging/log.txt");
  }));
  sweep.Signal(SIGHUP);
  const auto r = sweep.Wait();
  EXPECT_EQ(r.exit_code, 129) << r.err;
  EXPECT_THAT(r.err, HasSubstr("interrupted by SIGHUP; the running cells are marked interrupted"));
  for (const char* cell : {"cell-0000", "cell-0001"}) {
    const std::string dir = out_ + "/" + cell;
    EXPECT_THAT(testing::ReadText(dir + "/cell.log"), HasSubstr("interrupted by SIGHUP")) << cell;
    EXPECT_EQ(RunStatus(dir), "interrupted") << cell;
    EXPECT_EQ(RunStatus(dir + "/eval/last-failed-run"), "interrupted") << cell;
  }
}

// The non-comment lines of a shell script.
std::vector<std::string> CommandLines(const std::string& script) {
  std::vector<std::string> lines;
  for (const auto& line : Split(script, '\n'))
    if (!Trim(line).empty() && Trim(line)[0] != '#') lines.push_back(line);
  return lines;
}

TEST_F(CliSweep, SlurmScriptQuotesEveryValueOrRefusesIt) {
  const std::string out = dir_.File("a b'c $(touch pwned)");
  const std::string pwned = dir_.File("pwned");
  auto emit = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out, "--emit", "slurm",
                                "--partition", "short'; touch " + pwned + "; '", "--time",
                                "$(touch " + pwned + ")", "--sbatch-arg", "--comment=a b#c"});
  ASSERT_EQ(emit.exit_code, 0) << emit.err;
  const std::string path = out + "/sweep.sbatch";
  const std::string script = testing::ReadText(path);
  // sbatch's reading of #SBATCH lines: quotes group, a backslash escapes the next character.
  EXPECT_THAT(script, HasSubstr("#SBATCH --output='" + dir_.path() +
                                "/a b\\'c $(touch pwned)/cell-%4a/slurm-%A_%a.log'\n"));
  EXPECT_THAT(script, HasSubstr("#SBATCH --partition='short\\'; touch " + pwned + "; \\''\n"));
  EXPECT_THAT(script, HasSubstr("#SBATCH --time='$(touch " + pwned + ")'\n"));
  EXPECT_THAT(script, HasSubstr("#SBATCH --comment='a b#c'\n"));
  const ChildExit syntax = RunCapturing({"bash", "-n", path});
  EXPECT_EQ(syntax.code, 0) << syntax.err;
  const std::vector<std::string> commands = CommandLines(script);
  ASSERT_EQ(commands.size(), 1u) << script;
  EXPECT_THAT(commands[0], StartsWith("exec "));
  // The script itself, as an array task runs it: the cell runs in the folder with the space.
  const ChildExit task = RunCapturing({"bash", path}, {"SLURM_ARRAY_TASK_ID=2", "TSRL_QUIET=1"});
  ASSERT_EQ(task.code, 0) << task.err;
  EXPECT_THAT(testing::ReadText(out + "/cell-0002/manifest.yaml"), HasSubstr("status: complete"));
  EXPECT_FALSE(FileExists(pwned));

  // A line break cannot be quoted on an #SBATCH line: refused, naming the option.
  const std::vector<std::pair<std::string, std::string>> breaks = {
      {"--partition", "short\ntouch " + pwned},
      {"--time", "01:00:00\rx"},
      {"--sbatch-arg", "--account=lab\necho hi"},
  };
  for (const auto& [option, value] : breaks) {
    auto bad = testing::RunTsrl(
        {"sweep", "--spec", spec_, "--out", dir_.File("b"), "--emit", "slurm", option, value});
    EXPECT_EQ(bad.exit_code, 2) << option;
    EXPECT_THAT(bad.err, HasSubstr(option + ": a line break cannot be written"));
    EXPECT_FALSE(FileExists(dir_.File("b/sweep.sbatch")));
  }
  auto out_break =
      testing::RunTsrl({"sweep", "--spec", spec_, "--out", dir_.File("c\nd"), "--emit", "slurm"});
  EXPECT_EQ(out_break.exit_code, 2);
  EXPECT_THAT(out_break.err, HasSubstr("--out: a line break cannot be written"));
  auto shape = testing::RunTsrl({"sweep", "--spec", spec_, "--out", dir_.File("b"), "--emit",
                                 "slurm", "--sbatch-arg", "-A lab"});
  EXPECT_EQ(shape.exit_code, 2);
  EXPECT_THAT(shape.err, HasSubstr("give one sbatch option as --name or --name=value"));
  EXPECT_FALSE(FileExists(pwned));
}

// Every value the script repeats goes onto a line of its own kind: the header comment names the
// --collect command and the exec line the cell command, both with every input. A line break in
// any of them (a --set value, a --data path) would end the comment and make the rest a command
// bash runs, and stop sbatch reading the #SBATCH lines that follow; so it is refused, exit 2,
// however the value reaches the script.
TEST_F(CliSweep, SlurmScriptRefusesALineBreakInEveryInputItRepeats) {
  const std::string pwned = dir_.File("pwned");
  const std::string city_copy = dir_.File("ci\nty");
  std::filesystem::copy(city_.path(), city_copy, std::filesystem::copy_options::recursive);
  const std::vector<std::vector<std::string>> inputs = {
      {"--set", "city.name=a\ntouch " + pwned + " #"},
      {"--data", city_copy},
  };
  for (const auto& input : inputs) {
    std::vector<std::string> argv = {"sweep",        "--spec", spec_,  "--out",
                                     dir_.File("e"), "--emit", "slurm"};
    argv.insert(argv.end(), input.begin(), input.end());
    auto r = testing::RunTsrl(argv);
    EXPECT_EQ(r.exit_code, 2) << input[0] << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(input[0] + ": a line break cannot be written"));
    const std::string path = dir_.File("e/sweep.sbatch");
    if (FileExists(path)) {
      const std::string script = testing::ReadText(path);
      EXPECT_EQ(CommandLines(script).size(), 1u) << script;
      RunCapturing({"bash", path}, {"SLURM_ARRAY_TASK_ID=0", "TSRL_QUIET=1"});
      EXPECT_FALSE(FileExists(pwned)) << "the script ran a line of the --set value:\n" << script;
    }
    std::filesystem::remove_all(dir_.File("e"));
    std::filesystem::remove(pwned);
  }
}

// --train-seed picks one of a cell's training runs; a spec without train_seeds has one per cell.
TEST_F(CliSweep, ATrainSeedWithoutTheSpecsTrainSeedsIsRefused) {
  auto r = testing::RunTsrl(
      {"sweep", "--spec", spec_, "--out", out_, "--cell", "0", "--train-seed", "0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--train-seed 0: the spec has no train_seeds"));
  EXPECT_FALSE(FileExists(out_ + "/cell-0000"));
}

// With train_seeds, --emit slurm writes a training array first, one task per run not yet
// complete, each mapped to its cell and seed; the cells' array evaluates them after it.
TEST_F(CliSweep, EmitsATrainingArrayTaskPerUnfinishedRun) {
  testing::WriteText(spec_, "data: " + city_.path() +
                                "\nstages:\n  train-low: {}\n  train-high: {}\n"
                                "  eval: {baseline: SFG, uavs: 3, split: val}\n"
                                "train_seeds: [0, 2]\ngrid:\n  sim.K: [3, 5]\n");
  auto complete = [&](const std::string& cell, const std::string& seed) {
    const std::string run = out_ + "/" + cell + "/train-high/seed-" + seed;
    std::filesystem::create_directories(run);
    testing::WriteText(run + "/manifest.yaml", "status: complete\n");
  };
  complete("cell-0001", "2");
  auto emit = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--emit", "slurm"});
  ASSERT_EQ(emit.exit_code, 0) << emit.err;
  const std::string train = testing::ReadText(out_ + "/sweep-train.sbatch");
  EXPECT_THAT(train, HasSubstr("#SBATCH --array=0-2\n"));  // cell 1's seed 2 is done
  EXPECT_THAT(train, HasSubstr("#SBATCH --output=" + out_ + "/slurm-train/slurm-%A_%a.log\n"));
  EXPECT_THAT(train, HasSubstr("cells=(0 0 1)\nseeds=(0 2 0)\n"));
  EXPECT_TRUE(std::filesystem::is_directory(out_ + "/slurm-train"));
  EXPECT_THAT(testing::ReadText(out_ + "/sweep.sbatch"),
              HasSubstr("`sbatch --dependency=afterok:JOB --kill-on-invalid-dep=yes " + out_ +
                        "/sweep.sbatch`"));
  EXPECT_THAT(emit.out, HasSubstr("submit with: job=$(sbatch --parsable " + out_ +
                                  "/sweep-train.sbatch) && sbatch --dependency=afterok:${job%%;*}"
                                  " --kill-on-invalid-dep=yes " +
                                  out_ + "/sweep.sbatch"));
  // What each array task runs, as bash runs the script (with echo for exec); an index that is
  // not one of the array's stops the task instead of reading as 0.
  std::string script = train;
  const size_t exec = script.find("\nexec ");
  ASSERT_NE(exec, std::string::npos) << train;
  script.replace(exec + 1, 4, "echo");
  for (const auto& [task, cell_and_seed] :
       std::vector<std::pair<std::string, std::string>>{{"0", "--cell 0 --train-seed 0"},
                                                        {"1", "--cell 0 --train-seed 2"},
                                                        {"2", "--cell 1 --train-seed 0"}}) {
    const ChildExit r =
        RunCapturing({"/usr/bin/env", "SLURM_ARRAY_TASK_ID=" + task, "/bin/bash", "-c", script});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, ::testing::EndsWith(cell_and_seed + "\n")) << task;
  }
  for (const std::string task : {"", "3", "1+1", "a[$(touch x)]"}) {
    const ChildExit r =
        RunCapturing({"/usr/bin/env", "SLURM_ARRAY_TASK_ID=" + task, "/bin/bash", "-c", script});
    EXPECT_EQ(r.code, 2) << task << ": " << r.out;
    EXPECT_THAT(r.err, HasSubstr("not a task of its array (0 to 2)")) << task;
    EXPECT_EQ(r.out, "") << task;
  }
  const ChildExit unset =
      RunCapturing({"/usr/bin/env", "-u", "SLURM_ARRAY_TASK_ID", "/bin/bash", "-c", script});
  EXPECT_EQ(unset.code, 2) << unset.out;
  // Once every run is trained, only the cells' array is left, and the stale script goes.
  complete("cell-0000", "0");
  complete("cell-0000", "2");
  complete("cell-0001", "0");
  auto again = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--emit", "slurm"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_FALSE(FileExists(out_ + "/sweep-train.sbatch"));
  EXPECT_THAT(again.out, HasSubstr("submit with: sbatch " + out_ + "/sweep.sbatch"));
  // Nor is one left once every cell is complete and there is nothing to submit.
  testing::WriteText(out_ + "/sweep-train.sbatch", "#!/bin/bash\n");
  for (const char* cell : {"cell-0000", "cell-0001"})
    testing::WriteText(out_ + "/" + cell + "/manifest.yaml", "status: complete\n");
  auto done = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--emit", "slurm"});
  EXPECT_EQ(done.exit_code, 2);
  EXPECT_THAT(done.err, HasSubstr("nothing to submit"));
  EXPECT_FALSE(FileExists(out_ + "/sweep-train.sbatch"));
}

// An array task whose SLURM_ARRAY_TASK_ID is empty (sbatch did not read --array) runs
// `--cell ""`: that is no cell index, not "every cell".
TEST_F(CliSweep, AnEmptyCellIndexIsRefused) {
  auto r = testing::RunTsrl({"sweep", "--spec", spec_, "--out", out_, "--cell", ""});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("--cell"));
  EXPECT_FALSE(FileExists(out_ + "/cell-0000/manifest.yaml"));
}

}  // namespace
}  // namespace tsrl
