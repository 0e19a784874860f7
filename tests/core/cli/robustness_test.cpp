// What a user meets when input is bad or a run is disturbed, through the `tsrl` binary: one
// writer per folder, failed runs that change nothing, signals, checked numeric options, damaged
// model and data files, physically impossible wind, and the messages that say what happened.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <limits>

#include "core/config/run_folder.h"
#include "core/infer/weights.h"
#include "core/util/atomic_file.h"
#include "core/util/folder_lock.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using testing::RunTsrl;
using testing::RunTsrlWithEnv;

class CliRobustness : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    city_ = new testing::TempDir;
    testing::MakeSyntheticCity(city_->path(), 3, "hangzhou", {"data.orders_per_day=80"});
  }
  static void TearDownTestSuite() { delete city_; }
  static std::string City() { return city_->path(); }
  // A small eval of the city's val day.
  static std::vector<std::string> Eval(const std::string& out, std::vector<std::string> extra = {},
                                       const std::string& uavs = "5") {
    std::vector<std::string> args = {"eval", "--data", City(), "--baseline", "SFG", "--split",
                                     "val",  "--uavs", uavs,   "--out",      out};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  // An eval into `out` slow enough to be signalled while it plays (26 seeds, each episode made
  // 50 ms longer), sent `signals` at once when it has started.
  static testing::CommandResult SignalSlowEval(const testing::TempDir& out,
                                               const std::vector<int>& signals) {
    testing::BackgroundTsrl run(Eval(out.path(), {"--seeds",
                                                  "0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,"
                                                  "15,16,17,18,19,20,21,22,23,24,25"}),
                                {"TSRL_FAULT_INJECT=stall-episodes:50"});
    EXPECT_TRUE(testing::WaitFor(20, [&] { return FileExists(out.File(".staging/log.txt")); }));
    for (int signal : signals) run.Signal(signal);
    return run.Wait();
  }
  static testing::TempDir* city_;
};
testing::TempDir* CliRobustness::city_ = nullptr;

TEST_F(CliRobustness, ASecondWriterOfAFolderIsRefusedNamingTheFirst) {
  testing::TempDir out;
  {
    FolderLock held(out.path(), "eval");  // this test process is the first writer
    auto r = RunTsrl(Eval(out.path()));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_THAT(r.err,
                HasSubstr("is in use by another tsrl process (pid " + std::to_string(::getpid())));
    EXPECT_FALSE(FileExists(out.File("results.csv")));
  }
  // Released (and a lock file left by a finished process is taken over): the run goes ahead.
  auto r = RunTsrl(Eval(out.path()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(FileExists(out.File("results.csv")));
}

TEST_F(CliRobustness, TwoProcessesOnOneOutDoNotMixTheirOutputs) {
  testing::TempDir out;
  // The first one is slow (many seeds); the second starts while it holds the folder.
  testing::BackgroundTsrl first(
      Eval(out.path(), {"--seeds", "0,1,2,3,4,5,6,7,8,9,10,11"}),
      {"TSRL_FAULT_INJECT=stall-episodes:400"});  // ~5 s: room for a slow start under load
  ASSERT_TRUE(testing::WaitFor(20, [&] {
    return testing::ReadText(out.File(".lock")).find(std::to_string(first.pid())) !=
           std::string::npos;
  }));
  auto second = RunTsrl(Eval(out.path()));
  EXPECT_EQ(second.exit_code, 2);
  EXPECT_THAT(second.err, HasSubstr("in use by another tsrl process"));
  auto r = first.Wait();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(testing::ReadCsvRows(out.File("results.csv")).size(), 1u + 12);
}

TEST_F(CliRobustness, AFailedPreprocessLeavesTheCityFolderAsItWas) {
  testing::TempDir dir;
  auto ok = RunTsrl(
      {"preprocess", "--synthetic", "--set", "city.end_date=2022-05-04", "--out", dir.path()});
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const std::string config = testing::ReadText(dir.File("config.yaml"));
  const std::string orders = testing::ReadText(dir.File("orders.csv"));
  const std::string manifest = testing::ReadText(dir.File("manifest.yaml"));
  auto bad = RunTsrl({"preprocess", "--lade", testing::FixturePath("lade_missing_column.csv"),
                      "--config", "shanghai", "--out", dir.path()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(testing::ReadText(dir.File("config.yaml")), config);
  EXPECT_EQ(testing::ReadText(dir.File("orders.csv")), orders);
  EXPECT_EQ(testing::ReadText(dir.File("manifest.yaml")), manifest);
  EXPECT_THAT(testing::ReadText(dir.File("last-failed-run/manifest.yaml")),
              HasSubstr("status: failed"));
  EXPECT_THAT(testing::ReadText(dir.File("last-failed-run/log.txt")),
              HasSubstr("missing required columns"));
  // A later success clears the failed run away.
  ASSERT_EQ(RunTsrl({"preprocess", "--synthetic", "--set", "city.end_date=2022-05-04", "--out",
                     dir.path()})
                .exit_code,
            0);
  EXPECT_FALSE(FileExists(dir.File("last-failed-run")));
}

TEST_F(CliRobustness, SigtermStopsEvalCleanlyAndSaysSo) {
  testing::TempDir out;
  auto r = SignalSlowEval(out, {SIGTERM});
  EXPECT_EQ(r.exit_code, 143) << r.err;
  EXPECT_THAT(r.err, HasSubstr("interrupted by SIGTERM"));
  EXPECT_THAT(r.err, HasSubstr("is unchanged"));
  EXPECT_FALSE(FileExists(out.File("results.csv")));
  EXPECT_THAT(testing::ReadText(out.File("last-failed-run/manifest.yaml")),
              HasSubstr("status: interrupted"));
}

// A closed terminal, or a runner passing its own SIGHUP on (paper.sh), stops a run as SIGTERM
// does: without a handler tsrl died at once and its manifest stayed `status: running`.
TEST_F(CliRobustness, SighupStopsEvalCleanlyAsSigtermDoes) {
  testing::TempDir out;
  auto r = SignalSlowEval(out, {SIGHUP});
  EXPECT_EQ(r.exit_code, 129) << r.err;
  EXPECT_THAT(r.err, HasSubstr("interrupted by SIGHUP"));
  EXPECT_THAT(r.err, HasSubstr("is unchanged"));
  EXPECT_EQ(RunStatus(out.File("last-failed-run")), "interrupted");
}

// Slurm signals every process of a job step and a sweep cell forwards the signal too: the same
// interrupt arriving twice at once still stops the run cleanly.
TEST_F(CliRobustness, TheSameSigtermDeliveredTwiceStillStopsCleanly) {
  testing::TempDir out;
  auto r = SignalSlowEval(out, {SIGTERM, SIGTERM});
  EXPECT_EQ(r.exit_code, 143) << r.err;
  EXPECT_THAT(r.err, HasSubstr("interrupted by SIGTERM"));
  EXPECT_THAT(testing::ReadText(out.File("last-failed-run/manifest.yaml")),
              HasSubstr("status: interrupted"));
}

TEST_F(CliRobustness, AnInterruptInjectedAfterSomeEpisodesExits130) {
  testing::TempDir out;
  auto r = RunTsrlWithEnv({"TSRL_FAULT_INJECT=interrupt-after-episodes:1"},
                          Eval(out.path(), {"--seeds", "0,1,2,3"}));
  EXPECT_EQ(r.exit_code, 130) << r.err;
  EXPECT_THAT(r.err, HasSubstr("interrupted by SIGINT"));
  EXPECT_EQ(RunStatus(out.File("last-failed-run")), "interrupted");
}

TEST_F(CliRobustness, NumericListsAreCheckedLikeTheConfigKeysTheyFeed) {
  testing::TempDir out;
  for (const char* bad : {"0", "100000", "4294967316", "20,abc", "-5"}) {
    auto r = RunTsrl(Eval(out.path(), {}, bad));
    EXPECT_EQ(r.exit_code, 2) << bad;
    EXPECT_THAT(r.err, HasSubstr("--uavs")) << bad;
    EXPECT_THAT(r.err, HasSubstr("[1, 1000]")) << bad;
  }
  auto seeds = RunTsrl(Eval(out.path(), {"--seeds", "-1"}));
  EXPECT_EQ(seeds.exit_code, 2);
  EXPECT_THAT(seeds.err, HasSubstr("--seeds"));
  auto days = RunTsrl(Eval(out.path(), {"--days=-3"}));
  EXPECT_EQ(days.exit_code, 2);
  EXPECT_THAT(days.err, HasSubstr("--days: expected an integer in [0, 100000], got '-3'"));
  EXPECT_LT(days.err.size(), 200u);  // no 309-digit bound
  auto threads = RunTsrl(Eval(out.path(), {"--threads", "0"}));
  EXPECT_EQ(threads.exit_code, 2);
  EXPECT_THAT(threads.err, HasSubstr("--threads"));
}

TEST_F(CliRobustness, UnknownSubcommandsAndLogLevelsAreNamed) {
  auto r = RunTsrl({"frobnicate"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown subcommand 'frobnicate'"));
  EXPECT_THAT(r.err, HasSubstr("eval"));
  testing::TempDir out;
  auto level = RunTsrl(Eval(out.path(), {"--log-level", "loud"}));
  EXPECT_EQ(level.exit_code, 2);
  EXPECT_THAT(level.err, HasSubstr("'loud' is not one of trace, debug, info"));
}

TEST_F(CliRobustness, DirectoriesWhereFilesBelongAreRejected) {
  testing::TempDir out, dir;
  auto config = RunTsrl({"config", "--config", dir.path()});
  EXPECT_EQ(config.exit_code, 2);
  EXPECT_THAT(config.err, HasSubstr("is a directory"));
  auto lade = RunTsrl({"preprocess", "--lade", dir.path(), "--out", out.path()});
  EXPECT_EQ(lade.exit_code, 2);
  EXPECT_THAT(lade.err, HasSubstr("is a directory"));
  auto weather = RunTsrl({"fetch-weather", "--from-file", dir.path(), "--out", out.path()});
  EXPECT_EQ(weather.exit_code, 2);
  EXPECT_THAT(weather.err, HasSubstr("is a directory"));
}

TEST_F(CliRobustness, ALogInTheRunFolderHoldsWhatWasReadAndEveryEpisode) {
  testing::TempDir out;
  auto r = RunTsrl(Eval(out.path(), {"--seeds", "0,1"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string log = testing::ReadText(out.File("log.txt"));
  EXPECT_THAT(log, HasSubstr("read " + City() + ": "));
  EXPECT_THAT(log, HasSubstr("hours of wind"));
  EXPECT_THAT(log, HasSubstr("SFG u5 2022-05-02 seed 1: profit"));
  EXPECT_THAT(log, HasSubstr("episodes (1 methods"));
  // stderr keeps to the short lines; -v shows the detail, -q hides the notes.
  EXPECT_THAT(r.err, Not(HasSubstr("seed 1: profit")));
  testing::TempDir out2;
  auto verbose = RunTsrl(Eval(out2.path(), {"-v"}));
  EXPECT_THAT(verbose.err, HasSubstr("tsrl eval: debug: "));
}

// A trained model folder with a weight file the test then damages.
class DamagedModels : public CliRobustness {
 protected:
  void SetUp() override {
    if (!testing::CopyUntrainedModel("tsrl", model_.path()) ||
        !testing::CopyUntrainedModel("low", low_.path()))
      GTEST_SKIP() << "tsrl built without libtorch";
  }
  testing::CommandResult EvalModel() {
    return RunTsrl({"eval", "--data", City(), "--model", model_.path(), "--low", low_.path(),
                    "--split", "val", "--uavs", "5", "--out", out_.path()});
  }
  testing::TempDir low_, model_, out_;
};

TEST_F(DamagedModels, AFlippedByteFailsTheChecksum) {
  ASSERT_EQ(EvalModel().exit_code, 0);
  std::string bytes = testing::ReadText(model_.File("policy.bin"));
  bytes[bytes.size() / 2] ^= 0x40;
  testing::WriteText(model_.File("policy.bin"), bytes);
  auto r = EvalModel();
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("policy.bin: damaged weight file (checksum mismatch)"));
}

// A weight file that is not a file (a FIFO would block forever) is refused at once.
TEST_F(DamagedModels, AWeightFileThatIsAFifoIsRefusedAtOnce) {
  std::filesystem::remove(model_.File("policy.bin"));
  ASSERT_EQ(::mkfifo(model_.File("policy.bin").c_str(), 0644), 0);
  auto r = EvalModel();
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("policy.bin"));
  EXPECT_THAT(r.err, HasSubstr("not a regular file"));
}

TEST_F(DamagedModels, NonFiniteWeightsAreRejected) {
  WeightFile w = WeightFile::Load(low_.File("policy.bin"));
  std::vector<float> bias = w.Get("actor.2.bias").data;
  bias[0] = std::numeric_limits<float>::quiet_NaN();
  w.Put("actor.2.bias", {1}, bias);
  w.Save(low_.File("policy.bin"));  // a valid checksum over NaN
  auto r = EvalModel();
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("tensor 'actor.2.bias' holds non-finite values"));
}

TEST_F(DamagedModels, AHugeLengthFieldIsAnErrorNotAnAllocation) {
  // A TSRLW1 file (the layout without a checksum, still read; docs/formats.md §9.1) whose tensor
  // claims 4 x 10^9 values.
  std::string bytes = "TSRLW1\n";
  auto u32 = [&](uint32_t v) { bytes.append(reinterpret_cast<const char*>(&v), 4); };
  u32(1);
  u32(8);
  bytes += "null_key";
  u32(2);
  u32(65536);
  u32(65536);
  bytes += std::string(64, '\0');
  testing::WriteText(model_.File("policy.bin"), bytes);
  auto r = EvalModel();
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("damaged weight file (size of null_key)"));
}

TEST_F(DamagedModels, AnUnfinishedTrainingRunIsRefusedUnlessAllowed) {
  testing::WriteText(model_.File("manifest.yaml"), "command: train-high\nstatus: running\n");
  auto r = EvalModel();
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("did not complete (status: running)"));
  EXPECT_THAT(r.err, HasSubstr("--allow-incomplete"));
  auto allowed =
      RunTsrl({"eval", "--data", City(), "--model", model_.path(), "--low", low_.path(), "--split",
               "val", "--uavs", "5", "--allow-incomplete", "--out", out_.path()});
  EXPECT_EQ(allowed.exit_code, 0) << allowed.err;
  EXPECT_THAT(allowed.err, HasSubstr("warning: "));
}

TEST_F(CliRobustness, ACityFolderThatLostRowsIsDetected) {
  testing::TempDir copy;
  std::filesystem::copy(City(), copy.path(), std::filesystem::copy_options::recursive);
  std::filesystem::remove(copy.File(".lock"));
  std::string orders = testing::ReadText(copy.File("orders.csv"));
  orders.erase(orders.rfind('\n', orders.size() - 2) + 1);  // the last line, at its boundary
  testing::WriteText(copy.File("orders.csv"), orders);
  testing::TempDir out;
  auto r = RunTsrl({"eval", "--data", copy.path(), "--baseline", "SFG", "--out", out.path()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("orders.csv has "));
  EXPECT_THAT(r.err, HasSubstr("rerun tsrl preprocess"));
  // And weather.csv likewise, against what fetch-weather recorded.
  std::filesystem::copy_file(City() + "/orders.csv", copy.File("orders.csv"),
                             std::filesystem::copy_options::overwrite_existing);
  std::string weather = testing::ReadText(copy.File("weather.csv"));
  weather.replace(weather.find(",0\n"), 3, ",1\n");  // an hour marked as filled
  testing::WriteText(copy.File("weather.csv"), weather);
  auto w = RunTsrl({"eval", "--data", copy.path(), "--baseline", "SFG", "--out", out.path()});
  EXPECT_EQ(w.exit_code, 2);
  EXPECT_THAT(w.err, HasSubstr("weather.csv does not match the SHA-256"));
}

TEST(CliWeather, ImpossibleWindIsRejectedWithFileAndLine) {
  testing::TempDir city, files;
  ASSERT_EQ(RunTsrl({"preprocess", "--synthetic", "--set", "city.end_date=2022-05-01", "--out",
                     city.path()})
                .exit_code,
            0);
  auto csv = [&](const std::string& unit, const std::string& speed) {
    std::string text = "time,wind_speed_100m (" + unit + "),wind_direction_100m (°)\n";
    for (int h = 0; h < 24; ++h)
      text += fmt::format("2022-05-01T{:02d}:00,{},90\n", h, h == 5 ? speed : "3.0");
    std::string path = files.File(unit == "m/s" ? "w" + speed + ".csv" : "unit.csv");
    testing::WriteText(path, text);
    return path;
  };
  for (const char* speed : {"-50", "1e9"}) {
    std::string path = csv("m/s", speed);
    auto r = RunTsrl({"fetch-weather", "--from-file", path, "--out", city.path()});
    EXPECT_EQ(r.exit_code, 2) << speed;
    EXPECT_THAT(r.err, HasSubstr(path + ":7: wind speed")) << speed;
    EXPECT_THAT(r.err, HasSubstr("is not physical")) << speed;
  }
  EXPECT_FALSE(FileExists(city.File("weather.csv")));
  std::string unit = csv("furlongs", "3");
  auto u = RunTsrl({"fetch-weather", "--from-file", unit, "--out", city.path()});
  EXPECT_EQ(u.exit_code, 2);
  EXPECT_THAT(u.err, HasSubstr(unit + ":1: unknown wind speed unit 'furlongs'"));
  std::string nan_path = files.File("nan.csv");
  std::string text = "time,wind_speed_100m (m/s),wind_direction_100m (°)\n";
  for (int h = 0; h < 24; ++h)
    text += "2022-05-01T" + std::string(h < 10 ? "0" : "") + std::to_string(h) + ":00,nan,nan\n";
  testing::WriteText(nan_path, text);
  auto n = RunTsrl({"fetch-weather", "--from-file", nan_path, "--out", city.path()});
  EXPECT_EQ(n.exit_code, 2);
  EXPECT_THAT(n.err, HasSubstr("has a missing (null or NaN) wind"));
  EXPECT_THAT(n.err, Not(HasSubstr("none inside")));
}

}  // namespace
}  // namespace tsrl
