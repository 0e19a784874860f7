#include "core/data/synthetic.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/data/preprocess.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/progress.h"
#include "core/util/sha256.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

class SyntheticCalibration : public ::testing::TestWithParam<const char*> {};

// Over the preset's 92 days the synthetic city lands within 5 % of the configured orders per day
// and mean O-D distance, with every stop inside the bbox.
TEST_P(SyntheticCalibration, MatchesThePresetTargets) {
  Progress::SetQuiet(true);
  testing::TempDir tmp;
  PreprocessOptions opt;
  opt.synthetic = true;
  opt.out_dir = tmp.path();
  opt.config = LoadConfig({GetParam()}, {});
  opt.run.command = "preprocess";
  PreprocessResult r = RunPreprocess(opt);
  City city = LoadCity(tmp.path());
  ASSERT_EQ(city.days.size(), 92u);
  double per_day = double(city.orders.size()) / 92;
  EXPECT_NEAR(per_day, opt.config.data.orders_per_day, 0.05 * opt.config.data.orders_per_day);
  EXPECT_NEAR(city.meta.avg_od_km, opt.config.data.avg_od_km, 0.05 * opt.config.data.avg_od_km);
  for (const auto& o : city.orders)
    ASSERT_TRUE(opt.config.city.bbox.Contains(o.stop)) << o.order_id;
  EXPECT_EQ(r.report.Total(RowFate::kRejected), 0);
  EXPECT_EQ(r.report.Total(RowFate::kFiltered), 0);
  EXPECT_TRUE(city.meta.synthetic);
  // Acceptance peaks in the morning: more orders released 09-11 than 06-08 or after 21.
  int morning = 0, early = 0, late = 0;
  for (const auto& o : city.orders) {
    if (o.release_min >= 540 && o.release_min < 660) ++morning;
    if (o.release_min >= 360 && o.release_min < 480) ++early;
    if (o.release_min >= 1260) ++late;
  }
  EXPECT_GT(morning, 3 * early);
  EXPECT_GT(morning, 3 * late);
}

INSTANTIATE_TEST_SUITE_P(Presets, SyntheticCalibration, ::testing::Values("hangzhou", "shanghai"));

TEST(SyntheticLade, IsDeterministicPerSeed) {
  testing::TempDir tmp;
  Config a = LoadConfig({}, {"city.end_date=2022-05-05"});
  Config b = LoadConfig({}, {"city.end_date=2022-05-05", "data.seed=1"});
  WriteSyntheticLade(a, tmp.File("a1.csv"));
  WriteSyntheticLade(a, tmp.File("a2.csv"));
  WriteSyntheticLade(b, tmp.File("b.csv"));
  EXPECT_EQ(Sha256OfFile(tmp.File("a1.csv")), Sha256OfFile(tmp.File("a2.csv")));
  EXPECT_NE(Sha256OfFile(tmp.File("a1.csv")), Sha256OfFile(tmp.File("b.csv")));
}

TEST(SyntheticLade, UnreachableDistanceIsAUsageError) {
  testing::TempDir tmp;
  Config c = LoadConfig({}, {"data.avg_od_km=60", "city.end_date=2022-05-02"});
  EXPECT_THROW(WriteSyntheticLade(c, tmp.File("x.csv")), UsageError);
}

// The city name is a label: with a comma, quotes or a backslash, or 400 characters long, every
// synthetic row is kept and the name reaches meta.yaml and results.csv intact.
TEST(SyntheticLade, AnyOneLineCityNameKeepsEveryRowEndToEnd) {
  const std::string punctuated = "Hangzhou, West Lake \"Xihu\" \\ district";
  for (const std::string& name : {punctuated, std::string(400, 'x')}) {
    testing::TempDir city;
    auto pre = testing::RunTsrl({"preprocess", "--synthetic", "--set", "city.name=" + name, "--set",
                                 "city.end_date=2022-05-03", "--out", city.path(), "-q"});
    ASSERT_EQ(pre.exit_code, 0) << pre.err;
    const City loaded = LoadCity(city.path());
    EXPECT_EQ(loaded.meta.city, name);
    EXPECT_EQ(loaded.meta.rows_rejected, 0);
    EXPECT_EQ(loaded.meta.rows_read, loaded.meta.rows_kept);
    EXPECT_GT(loaded.orders.size(), 100u);
    if (name != punctuated) continue;
    testing::TempDir eval;
    ASSERT_EQ(
        testing::RunTsrl({"fetch-weather", "--synthetic", "--out", city.path(), "-q"}).exit_code,
        0);
    auto e = testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG", "--uavs", "2",
                               "--split", "val", "--out", eval.path(), "-q"});
    ASSERT_EQ(e.exit_code, 0) << e.err;
    const auto results = testing::ReadCsvRows(eval.File("results.csv"));
    ASSERT_GE(results.size(), 2u);
    EXPECT_EQ(results[0][0], "city");
    EXPECT_EQ(results[1][0], name);
  }
}

// A line break cannot go into a CSV field (docs/formats.md §1): refused up front, naming the key.
TEST(SyntheticLade, ACityNameWithALineBreakIsRefusedNamingTheKey) {
  testing::TempDir city;
  auto r = testing::RunTsrl({"preprocess", "--synthetic", "--set", "city.name=\"Hang\\nzhou\"",
                             "--set", "city.end_date=2022-05-03", "--out", city.path()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err,
              ::testing::HasSubstr("city.name: character 5 is a control character (code 10"));
  EXPECT_FALSE(FileExists(city.File("meta.yaml")));
}

}  // namespace
}  // namespace tsrl
