// A sweep with training stages, run locally with --jobs and as a Slurm array on a throwaway
// local cluster: both give the same sweep.csv (docs/running.md §10.4).

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "core/config/run_folder.h"
#include "core/util/atomic_file.h"
#include "support/slurm_cluster.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// sweep.csv without the decision times, which are measured, not computed.
std::vector<std::vector<std::string>> TableWithoutTimes(const std::string& path) {
  auto rows = testing::ReadCsvRows(path);
  if (rows.empty()) return rows;
  size_t column = 0;
  while (column < rows[0].size() && rows[0][column] != "decision_ms") ++column;
  for (auto& row : rows)
    if (column < row.size()) row.erase(row.begin() + long(column));
  return rows;
}

size_t CountSharedStage(const std::string& out, const std::string& stage) {
  size_t n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(out + "/shared"))
    if (entry.is_directory() && entry.path().filename().string().rfind(stage, 0) == 0) ++n;
  return n;
}

// The job id in `tsrl sweep --emit slurm --submit`'s "submitted job <id>; ..." (the cells'
// array), or "" when it printed none.
std::string SubmittedJob(const std::string& out) {
  const std::string marker = "submitted job ";
  const size_t at = out.find(marker);
  if (at == std::string::npos) return "";
  return out.substr(at + marker.size(), out.find(';', at) - at - marker.size());
}

// Submits the sweep `spec` into `out` on `cluster` and waits for its cells' array to end well;
// `*out_text` gets what the command printed.
void SubmitAndWait(const testing::SlurmCluster& cluster, const std::string& spec,
                   const std::string& out, std::string* out_text) {
  auto emit = testing::RunTsrlWithEnv(
      {cluster.ConfEnv()}, {"sweep", "--spec", spec, "--out", out, "--emit", "slurm", "--submit"});
  ASSERT_EQ(emit.exit_code, 0) << emit.err;
  *out_text = emit.out;
  const std::string job = SubmittedJob(emit.out);
  ASSERT_FALSE(job.empty()) << emit.out;
  ASSERT_TRUE(cluster.WaitForJob(job, 400)) << cluster.ShowJob(job) << cluster.Logs();
  EXPECT_THAT(cluster.ShowJob(job), Not(HasSubstr("ExitCode=1"))) << cluster.ShowJob(job);
}

class SweepWithTraining : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::MakeSyntheticCity(
        city_.path(), 8, "shanghai",
        {"uav.count=3", "sensing.count=4", "episode.end=10:00", "data.orders_per_day=60"});
    spec_ = dir_.File("spec.yaml");
    testing::WriteText(
        spec_, "data: " + city_.path() +
                   "\nstages:\n  train-low: {}\n  train-high: {}\n"
                   "  eval: {baseline: SFG, uavs: 3, split: val}\n"
                   "set: [low.train.total_steps=1500, low.hidden=32, high.train.total_steps=400,"
                   " high.train.bc_decisions=300, high.train.bc_epochs=2]\n"
                   "grid:\n  reward.lambda_shape: [1.0e-4, 2.0e-4]\n  high.train.seed: [1, 2]\n");
  }

  // `tsrl ablate` on the city into `out`, 3 UAVs, on the validation days with these episode seeds.
  std::vector<std::string> AblateArgs(const std::string& low, const std::string& out,
                                      const std::string& seeds) const {
    return {"ablate", "--data", city_.path(), "--low", low,       "--out", out,
            "--uavs", "3",      "--seeds",    seeds,   "--split", "val"};
  }

  // One cell (no grid) whose dispatcher trains with the seeds 1 and 2.
  void WriteSpecWithTrainSeeds() {
    testing::WriteText(
        spec_, "data: " + city_.path() +
                   "\nstages:\n  train-low: {}\n  train-high: {}\n"
                   "  eval: {baseline: SFG, uavs: 3, split: val}\n"
                   "seeds: [0, 1]\ntrain_seeds: [1, 2]\n"
                   "set: [low.train.total_steps=1500, low.hidden=32, high.train.total_steps=300,"
                   " high.train.bc_decisions=200, high.train.bc_epochs=1]\n");
  }

  testing::TempDir city_, dir_;
  std::string spec_;
};

TEST_F(SweepWithTraining, SlurmArrayGivesTheSameTableAsTheLocalRun) {
  const std::string local = dir_.File("local");
  auto r = testing::RunTsrl({"sweep", "--spec", spec_, "--out", local, "--jobs", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Every grid key is a Stage II key, so the four cells share one Stage I controller.
  EXPECT_EQ(CountSharedStage(local, "train-low"), 1u);
  ASSERT_EQ(testing::ReadCsvRows(local + "/sweep.csv").size(), 9u);  // 4 cells x (SFG, TSRL)

  if (!testing::SlurmCluster::Installed())
    GTEST_SKIP() << "Slurm is not installed (slurm-wlm; make setup installs it)";
  testing::SlurmCluster cluster(2);
  ASSERT_TRUE(cluster.ready()) << cluster.error();
  // A space, a quote and a % in the folder: sbatch reads the quoted #SBATCH lines as meant.
  const std::string slurm = dir_.File("slurm run's 100%");
  std::string emitted;
  ASSERT_NO_FATAL_FAILURE(SubmitAndWait(cluster, spec_, slurm, &emitted));
  const std::string job = SubmittedJob(emitted);
  for (int cell = 0; cell < 4; ++cell) {
    const std::string dir = slurm + "/cell-000" + std::to_string(cell);
    EXPECT_THAT(testing::ReadText(dir + "/manifest.yaml"), HasSubstr("status: complete"))
        << testing::ReadText(dir + "/cell.log");
    bool has_task_log = false;
    for (const auto& entry : std::filesystem::directory_iterator(dir))
      has_task_log |= entry.path().filename().string().rfind("slurm-" + job + "_", 0) == 0;
    EXPECT_TRUE(has_task_log) << dir;
  }
  EXPECT_EQ(CountSharedStage(slurm, "train-low"), 1u);
  auto collect = testing::RunTsrl({"sweep", "--spec", spec_, "--out", slurm, "--collect"});
  ASSERT_EQ(collect.exit_code, 0) << collect.err;
  EXPECT_EQ(TableWithoutTimes(slurm + "/sweep.csv"), TableWithoutTimes(local + "/sweep.csv"));
}

// The profit of `method` per (date, seed) at `uavs` in a results.csv.
std::map<std::string, double> EpisodeProfits(const std::string& path, const std::string& method,
                                             const std::string& uavs) {
  auto rows = testing::ReadCsvRows(path);
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < rows[0].size(); ++i) col[rows[0][i]] = i;
  std::map<std::string, double> out;
  for (size_t r = 1; r < rows.size(); ++r)
    if (rows[r][col["method"]] == method && rows[r][col["uavs"]] == uavs)
      out[rows[r][col["date"]] + "/" + rows[r][col["seed"]]] = std::stod(rows[r][col["profit"]]);
  return out;
}

TEST_F(SweepWithTraining, AblateTrainsTheVariantsAndPairsEachWithTsrl) {
  const std::string low = dir_.File("low");
  auto l = testing::RunTsrl({"train-low", "--data", city_.path(), "--steps", "1500", "--set",
                             "low.hidden=32", "--out", low});
  ASSERT_EQ(l.exit_code, 0) << l.err;
  const std::vector<std::string> budget = {"--set", "high.train.total_steps=400",
                                           "--set", "high.train.bc_decisions=300",
                                           "--set", "high.train.bc_epochs=2"};
  const std::string out = dir_.File("ablate");
  std::vector<std::string> args = {"ablate", "--data",  city_.path(), "--low", low,
                                   "--out",  out,       "--uavs",     "2,3",   "--seeds",
                                   "0,1",    "--split", "val"};
  args.insert(args.end(), budget.begin(), budget.end());
  auto r = testing::RunTsrl(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("w/o VS"));
  auto rows = testing::ReadCsvRows(out + "/ablation.csv");
  ASSERT_EQ(rows.size(), 9u);  // 4 variants x 2 fleet sizes
  EXPECT_EQ(rows[0][5], "delta_vs_tsrl");
  EXPECT_EQ(rows[1][1], "TSRL");
  EXPECT_EQ(rows[1][5], "");  // the reference
  // w/o SD at 3 UAVs against TSRL, by hand from the two cells' episodes.
  const auto tsrl = EpisodeProfits(out + "/cell-0000/eval/results.csv", "TSRL", "3");
  const auto wo_sd = EpisodeProfits(out + "/cell-0001/eval/results.csv", "w/o SD", "3");
  ASSERT_EQ(tsrl.size(), wo_sd.size());
  double sum_a = 0, sum_d = 0;
  for (const auto& [episode, profit] : tsrl) {
    sum_a += profit;
    sum_d += wo_sd.at(episode) - profit;
  }
  EXPECT_EQ(rows[4][1], "w/o SD");
  EXPECT_EQ(rows[4][2], "3");
  EXPECT_NEAR(std::stod(rows[4][5]), sum_d / sum_a, 1e-6);
  auto runtime = testing::ReadCsvRows(out + "/runtime.csv");
  ASSERT_EQ(runtime.size(), 5u);  // TSRL and w/o SD x 2 fleet sizes
  EXPECT_EQ(runtime[1][1], "TSRL");
  EXPECT_EQ(runtime[3][1], "w/o SD");

  // The pool ran the cells as `tsrl sweep --cell`; `tsrl ablate --cell` continues them as its
  // own (and the other way round), so either front end's resume advice works.
  std::vector<std::string> cell_args = args;
  cell_args.insert(cell_args.end(), {"--cell", "1"});
  auto cell = testing::RunTsrl(cell_args);
  ASSERT_EQ(cell.exit_code, 0) << cell.err;
  EXPECT_THAT(cell.err, Not(HasSubstr("train-high --data")));
  EXPECT_THAT(testing::ReadText(out + "/cell-0001/manifest.yaml"), HasSubstr("command: ablate"));
  auto as_sweep =
      testing::RunTsrl({"sweep", "--spec", out + "/ablation.yaml", "--out", out, "--cell", "1"});
  ASSERT_EQ(as_sweep.exit_code, 0) << as_sweep.err;

  // With --model the TSRL cell reuses that dispatcher instead of training one.
  const std::string reuse = dir_.File("reuse");
  args[6] = reuse;
  args.insert(args.end(), {"--model", out + "/cell-0000/train-high"});
  auto again = testing::RunTsrl(args);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(std::filesystem::is_symlink(reuse + "/cell-0000/train-high"));
  EXPECT_EQ(testing::ReadCsvRows(reuse + "/ablation.csv")[1],
            testing::ReadCsvRows(out + "/ablation.csv")[1]);
  auto bad = testing::RunTsrl(
      {"ablate", "--data", city_.path(), "--low", low, "--out", dir_.File("bad"), "--model", low});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("no model.yaml"));
}

// The mean profit of each training run of `method` at `uavs` in a results.csv, by train_seed.
std::map<std::string, double> RunMeans(const std::string& path, const std::string& method,
                                       const std::string& uavs) {
  auto rows = testing::ReadCsvRows(path);
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < rows[0].size(); ++i) col[rows[0][i]] = i;
  std::map<std::string, std::pair<double, int>> sums;
  for (size_t r = 1; r < rows.size(); ++r)
    if (rows[r][col["method"]] == method && rows[r][col["uavs"]] == uavs) {
      auto& [sum, n] = sums[rows[r][col["train_seed"]]];
      sum += std::stod(rows[r][col["profit"]]);
      ++n;
    }
  std::map<std::string, double> means;
  for (const auto& [seed, sum_n] : sums) means[seed] = sum_n.first / sum_n.second;
  return means;
}

// train_seeds: a sweep cell trains its dispatcher once per seed and evaluates the runs together;
// ablate --train-seeds reuses those runs as TSRL's and trains each variant per seed.
TEST_F(SweepWithTraining, TrainSeedsGiveEveryLearnedRowItsRuns) {
  WriteSpecWithTrainSeeds();
  const std::string sweep = dir_.File("sweep");
  auto r = testing::RunTsrl({"sweep", "--spec", spec_, "--out", sweep, "--jobs", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The printed table names each row's runs and the training seed's share of Δ's variance.
  EXPECT_THAT(r.out, HasSubstr("runs  train share"));
  EXPECT_THAT(r.out, ::testing::ContainsRegex("TSRL +3 +[0-9.]+ +[-+0-9.e]+ +2 +[0-9]+ %"));
  const std::string runs = sweep + "/cell-0000/train-high";
  for (const char* seed : {"1", "2"}) {
    EXPECT_THAT(testing::ReadText(runs + "/seed-" + seed + "/manifest.yaml"),
                HasSubstr("status: complete"));
    EXPECT_THAT(testing::ReadText(runs + "/seed-" + seed + "/config.yaml"),
                HasSubstr(std::string("    seed: ") + seed));
  }
  const auto means = RunMeans(sweep + "/cell-0000/eval/results.csv", "TSRL", "3");
  ASSERT_EQ(means.size(), 2u);
  EXPECT_TRUE(means.count("1") && means.count("2"));
  auto table = testing::ReadCsvRows(sweep + "/sweep.csv");
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < table[0].size(); ++i) col[table[0][i]] = i;
  ASSERT_EQ(table.size(), 3u);  // SFG and TSRL of the one cell
  const auto& tsrl = table[1][col["method"]] == "TSRL" ? table[1] : table[2];
  EXPECT_EQ(tsrl[col["runs"]], "2");
  EXPECT_EQ(tsrl[col["delta_interval"]], "two-level-bootstrap");
  EXPECT_NEAR(std::stod(tsrl[col["profit_mean"]]), (means.at("1") + means.at("2")) / 2, 1e-3);
  // A rerun trains nothing again.
  auto again = testing::RunTsrl({"sweep", "--spec", spec_, "--out", sweep});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(again.err, HasSubstr("1 cells: 1 complete, 0 to run"));

  // The ablation over the same two seeds, TSRL's runs reused from the sweep's cell.
  std::string low;
  for (const auto& entry : std::filesystem::directory_iterator(sweep + "/shared"))
    if (entry.is_directory() && entry.path().filename().string().rfind("train-low", 0) == 0)
      low = entry.path().string();
  const std::string out = dir_.File("ablate");
  std::vector<std::string> args = AblateArgs(low, out, "0,1");
  args.insert(args.end(), {"--train-seeds", "1,2", "--model", runs, "--jobs", "2", "--set",
                           "high.train.total_steps=300", "--set", "high.train.bc_decisions=200",
                           "--set", "high.train.bc_epochs=1", "--set", "low.train.total_steps=1500",
                           "--set", "low.hidden=32"});
  auto a = testing::RunTsrl(args);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_THAT(a.out, HasSubstr("two-level paired bootstrap over the training runs"));
  EXPECT_THAT(a.out,
              HasSubstr("training seed's share of each Δ's variance, by fleet size: w/o SD"));
  auto rows = testing::ReadCsvRows(out + "/ablation.csv");
  std::map<std::string, size_t> c;
  for (size_t i = 0; i < rows[0].size(); ++i) c[rows[0][i]] = i;
  ASSERT_EQ(rows.size(), 5u);  // 4 variants x 1 fleet size
  EXPECT_EQ(rows[2][c["variant"]], "w/o SD");
  EXPECT_EQ(rows[2][c["runs"]], "2");
  EXPECT_EQ(rows[2][c["delta_interval"]], "two-level-bootstrap");
  // Δ of w/o SD by hand: the mean of its runs' means against TSRL's, over TSRL's.
  const auto ref = RunMeans(out + "/cell-0000/eval/results.csv", "TSRL", "3");
  const auto wo_sd = RunMeans(out + "/cell-0001/eval/results.csv", "w/o SD", "3");
  ASSERT_EQ(wo_sd.size(), 2u);
  EXPECT_EQ(ref, means);  // the linked runs, flown again on the same episodes
  // Their training was complete, so cell 0 trained nothing (each seed's run is skipped).
  EXPECT_THAT(testing::ReadText(out + "/cell-0000/cell.log"), Not(HasSubstr("train-high --data")));
  const double a_mean = (ref.at("1") + ref.at("2")) / 2;
  const double b_mean = (wo_sd.at("1") + wo_sd.at("2")) / 2;
  EXPECT_NEAR(std::stod(rows[2][c["delta_vs_tsrl"]]), (b_mean - a_mean) / a_mean, 1e-6);
  // Without a seed-<s> run of TSRL for a training seed, the study is refused.
  auto missing = testing::RunTsrl({"ablate", "--data", city_.path(), "--low", low, "--out",
                                   dir_.File("missing"), "--train-seeds", "1,3", "--model", runs});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("seed-3 has no model.yaml"));
}

// Two cells that differ in a key training does not read (the bootstrap's repetitions) train
// the same models seed by seed. Against the base cell their runs are paired by training seed,
// so the Δ is exactly 0; drawn independently, runs of different seeds would widen it.
TEST_F(SweepWithTraining, CellsWithTheSameTrainingSeedsArePairedRunByRun) {
  WriteSpecWithTrainSeeds();
  testing::WriteText(spec_,
                     testing::ReadText(spec_) + "grid:\n  stats.bootstrap_reps: [2000, 1000]\n");
  const std::string sweep = dir_.File("sweep");
  auto r = testing::RunTsrl({"sweep", "--spec", spec_, "--out", sweep, "--jobs", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto base = RunMeans(sweep + "/cell-0000/eval/results.csv", "TSRL", "3");
  ASSERT_EQ(base.size(), 2u);
  EXPECT_EQ(RunMeans(sweep + "/cell-0001/eval/results.csv", "TSRL", "3"), base);
  ASSERT_NE(base.at("1"), base.at("2")) << "the seeds should give different runs here";
  auto table = testing::ReadCsvRows(sweep + "/sweep.csv");
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < table[0].size(); ++i) col[table[0][i]] = i;
  ASSERT_EQ(table.size(), 5u);  // (SFG, TSRL) x 2 cells
  for (size_t i = 1; i < table.size(); ++i) {
    EXPECT_EQ(table[i][col["base_cell"]], "cell-0000");
    if (table[i][col["cell"]] != "cell-0001") continue;
    EXPECT_EQ(table[i][col["delta_vs_base_cell"]], "0.000000") << table[i][col["method"]];
    EXPECT_EQ(table[i][col["base_cell_ci_low"]], "0.000000");
    EXPECT_EQ(table[i][col["base_cell_ci_high"]], "0.000000");
    EXPECT_EQ(table[i][col["base_cell_p_improve"]], "0.500000");
    // Paired run by run, TSRL's two runs add no variance (nor do the episodes): its share is
    // 0. SFG is one run a side, so its share cannot be estimated.
    EXPECT_EQ(table[i][col["base_cell_train_share"]],
              table[i][col["method"]] == "TSRL" ? "0.000000" : "");
  }
  EXPECT_THAT(r.out, HasSubstr("(seed 0 %)"));  // the stdout table says it too
}

// `tsrl ablate --cell 1 --train-seed S` for two seeds at once on a new folder: neither refuses
// the folder the other is making the study's, and each trains its own w/o SD run.
TEST_F(SweepWithTraining, AblationRunsOfAVariantTrainApartOnANewFolder) {
  const std::string low = dir_.File("low");
  auto l = testing::RunTsrl({"train-low", "--data", city_.path(), "--steps", "1500", "--set",
                             "low.hidden=32", "--out", low});
  ASSERT_EQ(l.exit_code, 0) << l.err;
  const std::string out = dir_.File("ablate");
  auto run = [&](const std::string& seed) {
    std::vector<std::string> args = AblateArgs(low, out, "0");
    args.insert(args.end(), {"--train-seeds", "1,2", "--set", "high.train.total_steps=200", "--set",
                             "high.train.bc_decisions=100", "--cell", "1", "--train-seed", seed});
    return args;
  };
  testing::BackgroundTsrl seed1(run("1")), seed2(run("2"));
  const auto r1 = seed1.Wait(), r2 = seed2.Wait();
  ASSERT_EQ(r1.exit_code, 0) << r1.err;
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  for (const char* seed : {"1", "2"})
    EXPECT_EQ(RunStatus(out + "/cell-0001/train-high/seed-" + seed), "complete");
  EXPECT_FALSE(std::filesystem::exists(out + "/cell-0000/train-high"));  // not asked for
}

// What `--cell C` printed after its two training runs were made apart: it reused both and
// trained nothing.
void ExpectReusedBothRuns(const std::string& err, const std::string& cell) {
  for (const char* seed : {"1", "2"})
    EXPECT_THAT(err, HasSubstr("training run " + cell + "/train-high/seed-" + seed +
                               " is complete, reused"));
  EXPECT_THAT(err, Not(HasSubstr("train-high --data")));
}

// --cell C --train-seed S: each training run of a cell in a process of its own, side by side
// (what paper.sh and a cluster run as separate tasks); --cell C then evaluates them, and the
// table is the one a single process makes.
TEST_F(SweepWithTraining, TrainingRunsOfACellRunApartAndGiveTheSameTable) {
  WriteSpecWithTrainSeeds();
  const std::string whole = dir_.File("whole"), apart = dir_.File("apart");
  auto one = testing::RunTsrl({"sweep", "--spec", spec_, "--out", whole, "--jobs", "1"});
  ASSERT_EQ(one.exit_code, 0) << one.err;

  testing::BackgroundTsrl seed1(
      {"sweep", "--spec", spec_, "--out", apart, "--cell", "0", "--train-seed", "1"});
  testing::BackgroundTsrl seed2(
      {"sweep", "--spec", spec_, "--out", apart, "--cell", "0", "--train-seed", "2"});
  const auto r1 = seed1.Wait(), r2 = seed2.Wait();
  ASSERT_EQ(r1.exit_code, 0) << r1.err;
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  const std::string cell = apart + "/cell-0000";
  for (const char* seed : {"1", "2"}) {
    EXPECT_EQ(RunStatus(cell + "/train-high/seed-" + seed), "complete");
    EXPECT_THAT(testing::ReadText(cell + "/train-seed-" + seed + ".log"),
                HasSubstr("seed-" + std::string(seed)));
  }
  EXPECT_EQ(CountSharedStage(apart, "train-low"), 1u);  // made once, under its lock
  EXPECT_NE(RunStatus(cell), "complete");               // the cell is done once its eval is
  EXPECT_FALSE(std::filesystem::exists(cell + "/eval"));
  auto again = testing::RunTsrl(
      {"sweep", "--spec", spec_, "--out", apart, "--cell", "0", "--train-seed", "2"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(again.err,
              HasSubstr("training run " + cell + "/train-high/seed-2 is complete, reused"));

  auto rest = testing::RunTsrl({"sweep", "--spec", spec_, "--out", apart, "--cell", "0"});
  ASSERT_EQ(rest.exit_code, 0) << rest.err;
  ExpectReusedBothRuns(rest.err, cell);
  auto collect = testing::RunTsrl({"sweep", "--spec", spec_, "--out", apart, "--collect"});
  ASSERT_EQ(collect.exit_code, 0) << collect.err;
  EXPECT_EQ(TableWithoutTimes(apart + "/sweep.csv"), TableWithoutTimes(whole + "/sweep.csv"));

  // A seed the spec does not train, or --train-seed without its cell, is refused.
  auto other = testing::RunTsrl(
      {"sweep", "--spec", spec_, "--out", apart, "--cell", "0", "--train-seed", "3"});
  EXPECT_EQ(other.exit_code, 2);
  EXPECT_THAT(other.err, HasSubstr("--train-seed 3: the spec's train_seeds are 1, 2"));
  auto alone = testing::RunTsrl({"sweep", "--spec", spec_, "--out", apart, "--train-seed", "1"});
  EXPECT_EQ(alone.exit_code, 2);
  EXPECT_THAT(alone.err, HasSubstr("--train-seed goes with --cell"));

  // On a cluster: the training array, then the cells' array after it (afterok).
  if (!testing::SlurmCluster::Installed())
    GTEST_SKIP() << "Slurm is not installed (slurm-wlm; make setup installs it)";
  testing::SlurmCluster cluster(2);
  ASSERT_TRUE(cluster.ready()) << cluster.error();
  const std::string slurm = dir_.File("slurm");
  std::string emitted;
  ASSERT_NO_FATAL_FAILURE(SubmitAndWait(cluster, spec_, slurm, &emitted));
  EXPECT_THAT(emitted, HasSubstr("submitted training job "));
  // The training array trained both runs (a log each), and the cell's task only evaluated.
  size_t training_logs = 0;
  for (const auto& entry : std::filesystem::directory_iterator(slurm + "/slurm-train"))
    training_logs += entry.path().filename().string().rfind("slurm-", 0) == 0;
  EXPECT_EQ(training_logs, 2u);
  for (const char* seed : {"1", "2"})
    EXPECT_THAT(testing::ReadText(slurm + "/cell-0000/train-seed-" + seed + ".log"),
                HasSubstr("seed-" + std::string(seed)));
  std::string cell_task_log;
  for (const auto& entry : std::filesystem::directory_iterator(slurm + "/cell-0000"))
    if (entry.path().filename().string().rfind("slurm-", 0) == 0)
      cell_task_log = testing::ReadText(entry.path().string());
  ExpectReusedBothRuns(cell_task_log, slurm + "/cell-0000");
  auto slurm_collect = testing::RunTsrl({"sweep", "--spec", spec_, "--out", slurm, "--collect"});
  ASSERT_EQ(slurm_collect.exit_code, 0) << slurm_collect.err;
  EXPECT_EQ(TableWithoutTimes(slurm + "/sweep.csv"), TableWithoutTimes(whole + "/sweep.csv"));
}

}  // namespace
}  // namespace tsrl
