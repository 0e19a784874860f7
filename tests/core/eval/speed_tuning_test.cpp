// `tsrl tune-speed` and the `tuned` speed controller: the best constant airspeed per fleet size
// on paired validation episodes, flown by name in eval.

#include "core/eval/speed_tuning.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/eval/paired.h"
#include "core/policy/tuned_speed.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/progress.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;

class SpeedTuning : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Progress::SetQuiet(true);
    city_ = new testing::TempDir;
    testing::MakeSyntheticCity(city_->path(), 4, "shanghai", {"data.orders_per_day=120"});
  }
  static void TearDownTestSuite() { delete city_; }
  static testing::TempDir* city_;
};
testing::TempDir* SpeedTuning::city_ = nullptr;

TEST_F(SpeedTuning, EveryCandidatePlaysTheSameEpisodesAndTheBestMeanWins) {
  Config c = LoadConfigOver(city_->File("config.yaml"), {}, {"uav.count=6"});
  ScenarioSource source = ScenarioSource::FromCityFolder(c, city_->path());
  auto episodes = EpisodeGrid(source.Days(DaySplit::kTrain), 2);
  SpeedComparison cmp = CompareConstantSpeeds(source, c, "sfg", {0.5, 0.8, 1.0}, episodes, 2);
  ASSERT_EQ(cmp.candidates.size(), 3u);
  size_t best = 0;
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(cmp.candidates[k].profits.size(), episodes.size());
    if (Mean(cmp.candidates[k].profits) > Mean(cmp.candidates[best].profits)) best = k;
  }
  EXPECT_EQ(cmp.best, best);
  // Paired against v_max; v_max against itself is exactly 0.
  EXPECT_EQ(cmp.candidates[2].vs_max.delta, 0);
  EXPECT_EQ(cmp.candidates[0].vs_max.n, static_cast<int>(episodes.size()));
  // The same on one thread as on two.
  SpeedComparison one = CompareConstantSpeeds(source, c, "sfg", {0.5, 0.8, 1.0}, episodes, 1);
  for (size_t k = 0; k < 3; ++k) EXPECT_EQ(one.candidates[k].profits, cmp.candidates[k].profits);
}

TEST_F(SpeedTuning, TuneSpeedWritesTunedYamlThatEvalFliesByName) {
  testing::TempDir tuned, out;
  auto t = testing::RunTsrl({"tune-speed", "--data", city_->path(), "--uavs", "4,6", "--fractions",
                             "0.6,0.9,1", "--seeds", "2", "--out", tuned.path()});
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_THAT(t.out, HasSubstr("6 UAVs:"));
  TunedSpeeds speeds = ReadTunedSpeeds(tuned.path());
  ASSERT_EQ(speeds.fraction.size(), 2u);
  EXPECT_EQ(testing::ReadCsvRows(tuned.File("tuning.csv")).size(), 1u + 2 * 3);
  auto e = testing::RunTsrl({"eval", "--data", city_->path(), "--baseline", "SFG", "--speed",
                             "max,tuned", "--tuned", tuned.path(), "--uavs", "4,6", "--split",
                             "val", "--out", out.path()});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_THAT(testing::ReadText(out.File("summary.csv")), HasSubstr(",SFG+tuned,6,"));
  // A fleet size it was not tuned for names the command that adds it.
  auto missing = testing::RunTsrl({"eval", "--data", city_->path(), "--baseline", "SFG", "--speed",
                                   "tuned", "--tuned", tuned.path(), "--uavs", "5", "--split",
                                   "val", "--out", out.path()});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("has no speed for 5 UAVs; tune every fleet size again"));
  auto none = testing::RunTsrl({"eval", "--data", city_->path(), "--baseline", "SFG", "--speed",
                                "tuned", "--split", "val", "--out", out.path()});
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_THAT(none.err, HasSubstr("--tuned DIR"));
}

// The advice for a missing fleet size tunes every fleet size again: tune-speed rewrites
// tuned.yaml, so advice naming only the missing one would delete the others.
TEST(TunedSpeeds, AMissingFleetSizeIsAdvisedWithEveryFleetSize) {
  TunedSpeeds t;
  t.fraction = {{20, 0.8}, {25, 0.9}};
  EXPECT_EQ(TunedFractionFor(t, 25, "runs/tuned"), 0.9);
  try {
    TunedFractionFor(t, 30, "runs/tuned");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("--uavs 20,25,30 --out runs/tuned"));
  }
  // ... and tunes them the way the file says they were: dispatcher and episodes.
  t.dispatcher = "dfg";
  t.split = "val";
  t.days = 1;
  t.seeds = 2;
  try {
    TunedFractionFor(t, 30, "runs/tuned");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("--uavs 20,25,30 --dispatcher dfg --split val --days 1 "
                                    "--seeds 2 --out runs/tuned"));
  }
}

}  // namespace
}  // namespace tsrl
