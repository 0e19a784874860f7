#include "core/data/synthetic.h"

#include <gtest/gtest.h>

#include "core/data/preprocess.h"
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

}  // namespace
}  // namespace tsrl
