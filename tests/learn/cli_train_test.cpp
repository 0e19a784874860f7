// The training commands end to end through the `tsrl` binary on a tiny synthetic city.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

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

}  // namespace
}  // namespace tsrl
