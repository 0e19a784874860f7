// The training commands end to end through the `tsrl` binary on a tiny synthetic city.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>

#include "core/config/run_folder.h"
#include "core/util/atomic_file.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;

TEST(CliTrain, TrainLowThenTrainHighThenEvalTheModel) {
  testing::TempDir city, low, high, eval;
  const std::vector<std::string> tiny = {"uav.count=3", "sensing.count=4", "episode.end=10:00",
                                         "data.orders_per_day=60"};
  testing::MakeSyntheticCity(city.path(), 10, "shanghai", tiny);
  auto l = testing::RunTsrl({"train-low", "--data", city.path(), "--steps", "1500", "--seed", "3",
                             "--set", "low.hidden=32", "--out", low.path()});
  ASSERT_EQ(l.exit_code, 0) << l.err;
  EXPECT_THAT(l.out, HasSubstr("max speed    learned"));
  auto h = testing::RunTsrl({"train-high", "--data", city.path(), "--low", low.path(), "--steps",
                             "400", "--variant", "wo-sd", "--set", "high.train.bc_decisions=300",
                             "--set", "high.train.bc_epochs=2", "--out", high.path()});
  ASSERT_EQ(h.exit_code, 0) << h.err;
  EXPECT_THAT(h.out, HasSubstr("train-high (w/o SD)"));
  EXPECT_THAT(testing::ReadText(high.File("config.yaml")),
              HasSubstr("max_speed_kmh: 36"));  // the city's preset
  const std::string timing = testing::ReadText(high.File("timing.csv"));
  for (const char* phase :
       {"start: demonstrations,", "start: cloning,", "collect: observation,",
        "collect: policy,", "collect: recording,", "collect: flight,", "update: backward,"})
    EXPECT_THAT(timing, HasSubstr(phase));
  auto e = testing::RunTsrl({"eval", "--data", city.path(), "--model", high.path(), "--baseline",
                             "sfg", "--uavs", "3", "--split", "val", "--out", eval.path()});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_THAT(e.out, HasSubstr("w/o SD"));
  EXPECT_THAT(testing::ReadText(eval.File("summary.csv")), HasSubstr(",w/o SD,3,"));
  // Bad usage exits 2 with the reason.
  auto missing = testing::RunTsrl(
      {"train-high", "--data", city.path(), "--low", city.path(), "--out", high.path() + "/x"});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("low.yaml"));
  auto again =
      testing::RunTsrl({"train-low", "--data", city.path(), "--steps", "100", "--out", low.path()});
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_THAT(again.err, HasSubstr("--resume"));
}

// timing.csv says where a run's wall time went; its phases sum to the run's seconds.
TEST(CliTrain, TimingAccountsForTheWholeRun) {
  testing::TempDir city, low;
  testing::MakeSyntheticCity(city.path(), 6, "shanghai",
                             {"uav.count=3", "sensing.count=4", "episode.end=10:00"});
  auto l = testing::RunTsrl({"train-low", "--data", city.path(), "--steps", "1200", "--set",
                             "low.hidden=32", "--out", low.path()});
  ASSERT_EQ(l.exit_code, 0) << l.err;
  double sum = 0;
  std::set<std::string> phases;
  auto rows = testing::ReadCsvRows(low.File("timing.csv"));
  ASSERT_EQ(rows[0], (std::vector<std::string>{"phase", "seconds", "share"}));
  for (size_t k = 1; k < rows.size(); ++k) {
    phases.insert(rows[k][0]);
    sum += std::stod(rows[k][1]);
  }
  for (const char* phase : {"start", "validation", "collect", "collect: speed policy",
                            "collect: flight", "update: old values", "update: forward",
                            "update: backward", "update: optimiser", "checkpoint"})
    EXPECT_TRUE(phases.count(phase)) << phase;
  const double seconds = std::stod(ManifestValue(low.path(), "", "seconds"));
  EXPECT_NEAR(sum, seconds, 0.05 * seconds + 0.1);
}

// One thread count per process: libtorch and the OpenBLAS under it get the --threads given, and
// the manifest says so (before, OpenBLAS reported the machine's cores under --threads 1).
TEST(CliTrain, TorchAndBlasGetTheThreadsGiven) {
  testing::TempDir city;
  testing::MakeSyntheticCity(city.path(), 6, "shanghai",
                             {"uav.count=3", "sensing.count=4", "episode.end=10:00"});
  for (const std::string threads : {"1", "2"}) {
    testing::TempDir low;
    auto l = testing::RunTsrl({"train-low", "--data", city.path(), "--steps", "600", "--set",
                               "low.hidden=32", "--threads", threads, "--out", low.path()});
    ASSERT_EQ(l.exit_code, 0) << l.err;
    EXPECT_EQ(ManifestValue(low.path(), "", "torch_threads"), threads);
    const std::string blas = ManifestValue(low.path(), "", "blas");
    if (blas.find("OpenBLAS") == std::string::npos) continue;  // no thread count to check
    EXPECT_THAT(blas, HasSubstr("(threads " + threads + ")"));
  }
}

// An untrained model folder of any learned method is what eval reads.
TEST(CliTrain, InitModelWritesAnUntrainedFolderThatEvalFlies) {
  testing::TempDir city, low, deco, eval;
  testing::MakeSyntheticCity(city.path(), 3, "shanghai", {"uav.count=3", "sensing.count=4"});
  ASSERT_EQ(testing::RunTsrl(
                {"init-model", "--method", "low", "--data", city.path(), "--out", low.path()})
                .exit_code,
            0);
  auto d = testing::RunTsrl({"init-model", "--method", "DECO", "--data", city.path(), "--low",
                             low.path(), "--out", deco.path()});
  ASSERT_EQ(d.exit_code, 0) << d.err;
  EXPECT_THAT(testing::ReadText(deco.File("model.yaml")), HasSubstr("method: \"DECO\""));
  EXPECT_EQ(ManifestValue(deco.path(), "", "untrained"), "true");
  auto e = testing::RunTsrl({"eval", "--data", city.path(), "--model", deco.path(), "--uavs", "3",
                             "--split", "val", "--out", eval.path()});
  ASSERT_EQ(e.exit_code, 0) << e.err;  // the controller is the one model.yaml names
  EXPECT_THAT(testing::ReadText(eval.File("summary.csv")), HasSubstr(",DECO,3,"));
  auto bad = testing::RunTsrl({"init-model", "--method", "decoo", "--out", eval.path() + "/x"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("unknown learned method 'decoo'"));
  // --low must be a velocity controller; a folder of the other kind is not overwritten.
  auto not_low = testing::RunTsrl(
      {"init-model", "--method", "tsrl", "--low", city.path(), "--out", eval.path() + "/y"});
  EXPECT_EQ(not_low.exit_code, 2);
  EXPECT_THAT(not_low.err, HasSubstr("low.yaml"));
  auto other_kind = testing::RunTsrl({"init-model", "--method", "low", "--out", deco.path()});
  EXPECT_EQ(other_kind.exit_code, 2);
  EXPECT_THAT(other_kind.err, HasSubstr("holds an untrained dispatcher (model.yaml)"));
}

TEST(CliTrain, MethodAndVariantThatDisagreeAreRefused) {
  testing::TempDir out;
  auto r = testing::RunTsrl({"train-high", "--data", out.path(), "--low", out.path(), "--method",
                             "deco", "--variant", "tsrl", "--out", out.path()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--method deco and --variant tsrl name different methods"));
}

}  // namespace
}  // namespace tsrl
