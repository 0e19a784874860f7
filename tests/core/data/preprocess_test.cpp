#include "core/data/preprocess.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/data/lade.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/progress.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;

class PreprocessQuirks : public ::testing::Test {
 protected:
  void SetUp() override {
    Progress::SetQuiet(true);
    PreprocessOptions opt;
    opt.lade_path = testing::FixturePath("lade_quirks.csv");
    opt.out_dir = tmp_.path();
    opt.config = LoadConfig({}, {"city.start_date=2022-05-01", "city.end_date=2022-05-03"});
    opt.run.command = "preprocess";
    result_ = RunPreprocess(opt);
    city_ = LoadCity(tmp_.path());
  }
  const CityOrder& Order(const std::string& id) {
    for (const auto& o : city_.orders)
      if (o.order_id == id) return o;
    throw std::runtime_error("no order " + id);
  }
  testing::TempDir tmp_;
  PreprocessResult result_;
  City city_;
};

TEST_F(PreprocessQuirks, DepotIsTheMedianOfTheAcceptGps) {
  // Kept rows with accept GPS: (120.21, 30.28), (120.22, 30.29), (120.23, 30.30), (120.24, 30.31).
  EXPECT_NEAR(city_.meta.depot.lng, 120.225, 1e-9);
  EXPECT_NEAR(city_.meta.depot.lat, 30.295, 1e-9);
  EXPECT_EQ(city_.meta.depot_source, "median_accept_gps");
}

TEST_F(PreprocessQuirks, DeadlinesAreClampedWindows) {
  EXPECT_EQ(Order("1").deadline_min, 540 + 100);  // within [60, 480]
  EXPECT_EQ(Order("2").deadline_min, 600 + 60);   // 30 min raised to 60
  EXPECT_EQ(Order("3").deadline_min, 480 + 480);  // 600 min cut to 480
  EXPECT_EQ(Order("15").deadline_min, 1430 + 130);
  EXPECT_EQ(Order("16").release_min, -60);
  EXPECT_EQ(result_.report.Count("deadline_window_raised_to_min"), 2);
  EXPECT_EQ(result_.report.Count("deadline_window_cut_to_max"), 1);
}

TEST_F(PreprocessQuirks, ProjectsAboutTheDepotAndMeasuresHaversine) {
  const CityOrder& o = Order("1");
  const double k = kEarthRadiusM * M_PI / 180;
  EXPECT_NEAR(o.x_m, k * (120.2 - 120.225) * std::cos(30.295 * M_PI / 180), 0.01);
  EXPECT_NEAR(o.y_m, k * (30.3 - 30.295), 0.01);
  EXPECT_NEAR(o.od_km, HaversineM({120.225, 30.295}, {120.2, 30.3}) / 1000, 1e-4);
}

TEST_F(PreprocessQuirks, WritesEveryFileAndAccountsForEveryRow) {
  for (const char* f : {"orders.csv", "days.csv", "meta.yaml", "preprocess_report.csv",
                        "config.yaml", "overrides.txt", "manifest.yaml"})
    EXPECT_TRUE(FileExists(tmp_.File(f))) << f;
  EXPECT_EQ(city_.meta.orders_total, 6);
  auto report = testing::ReadCsvRows(tmp_.File("preprocess_report.csv"));
  EXPECT_EQ(report[0], (std::vector<std::string>{"kind", "reason", "count", "first_line"}));
  std::map<std::string, int64_t> by_kind;
  for (size_t i = 1; i < report.size(); ++i) by_kind[report[i][0]] += std::stoll(report[i][2]);
  EXPECT_EQ(by_kind["rejected"], 7);
  EXPECT_EQ(by_kind["filtered"], 3);
  EXPECT_THAT(testing::ReadText(tmp_.File("meta.yaml")), HasSubstr("rows_read: 16"));
  EXPECT_THAT(testing::ReadText(tmp_.File("manifest.yaml")), HasSubstr("status: complete"));
  EXPECT_THAT(result_.table1, HasSubstr("Total Orders         6"));
}

TEST_F(PreprocessQuirks, DaysAreListedWithTheirSplitAndCounts) {
  ASSERT_EQ(city_.days.size(), 3u);  // 3 days -> split scaled to 1/1/1
  EXPECT_EQ(city_.days[0].orders, 3);
  EXPECT_EQ(city_.days[1].orders, 2);
  EXPECT_EQ(city_.days[2].orders, 1);
  EXPECT_EQ(city_.days[0].split, DaySplit::kTrain);
  EXPECT_EQ(city_.days[1].split, DaySplit::kVal);
  EXPECT_EQ(city_.days[2].split, DaySplit::kTest);
  EXPECT_FALSE(result_.split_note.empty());
}

TEST(AllocateSplit, KeepsTheConfiguredSplitOrScalesIt) {
  EXPECT_EQ(AllocateSplit(92, {72, 10, 10}), (std::array<int, 3>{72, 10, 10}));
  EXPECT_EQ(AllocateSplit(15, {72, 10, 10}), (std::array<int, 3>{11, 2, 2}));
  EXPECT_EQ(AllocateSplit(3, {72, 10, 10}), (std::array<int, 3>{1, 1, 1}));
  EXPECT_EQ(AllocateSplit(10, {1, 0, 1}), (std::array<int, 3>{5, 0, 5}));
  for (int n = 1; n < 200; ++n) {
    auto s = AllocateSplit(n, {72, 10, 10});
    EXPECT_EQ(s[0] + s[1] + s[2], n);
  }
}

TEST(BuildCity, DownSamplesEachDayToTheCapDeterministically) {
  Config c =
      LoadConfig({}, {"city.start_date=2022-05-01", "city.end_date=2022-05-02", "data.seed=3"});
  auto make_rows = [] {
    LadeReadResult rows;
    for (int i = 0; i < 50; ++i) {
      LadeOrder o;
      o.order_id = std::to_string(i);
      o.date = *ParseIsoDate(i < 30 ? "2022-05-01" : "2022-05-02");
      o.accept_min = 600 + i;
      o.delivery_min = 700 + i;
      o.stop = {120.2, 30.3};
      o.accept_gps = {120.21, 30.28};
      o.line = i + 2;
      rows.orders.push_back(o);
    }
    return rows;
  };
  RowReport r1, r2;
  std::string note;
  City a = BuildCity(make_rows(), c, 10, &r1, &note);
  City b = BuildCity(make_rows(), c, 10, &r2, &note);
  EXPECT_EQ(a.orders.size(), 20u);
  EXPECT_EQ(r1.Count("downsampled"), 30);
  ASSERT_EQ(a.orders.size(), b.orders.size());
  for (size_t i = 0; i < a.orders.size(); ++i)
    EXPECT_EQ(a.orders[i].order_id, b.orders[i].order_id);
  EXPECT_EQ(a.days[0].orders, 10);
  EXPECT_EQ(a.days[1].orders, 10);
  RowReport r3;
  City all = BuildCity(make_rows(), c, 0, &r3, &note);
  EXPECT_EQ(all.orders.size(), 50u);
  EXPECT_EQ(r3.Count("downsampled"), 0);
}

TEST(BuildCity, ConfiguredDepotOverridesTheMedian) {
  Config c = LoadConfig(
      {}, {"city.depot=[120.3, 30.2]", "city.start_date=2022-05-01", "city.end_date=2022-05-01"});
  LadeReadResult rows;
  LadeOrder o;
  o.order_id = "x";
  o.date = c.city.start_date;
  o.accept_min = 600;
  o.delivery_min = 700;
  o.stop = {120.2, 30.3};
  o.accept_gps = {120.21, 30.28};
  rows.orders.push_back(o);
  RowReport r;
  std::string note;
  City city = BuildCity(std::move(rows), c, 0, &r, &note);
  EXPECT_EQ(city.meta.depot.lng, 120.3);
  EXPECT_EQ(city.meta.depot_source, "config");
}

TEST(RunPreprocess, NothingKeptIsAUsageErrorThatKeepsTheReportBesideTheUntouchedFolder) {
  Progress::SetQuiet(true);
  testing::TempDir tmp;
  PreprocessOptions opt;
  opt.lade_path = testing::FixturePath("lade_quirks.csv");
  opt.out_dir = tmp.path();
  opt.config = LoadConfig({"shanghai"}, {});  // wrong city: everything filtered
  opt.run.command = "preprocess";
  EXPECT_THROW(RunPreprocess(opt), UsageError);
  // Nothing of the folder itself changed; the failed run's files are set aside.
  EXPECT_FALSE(FileExists(tmp.File("config.yaml")));
  EXPECT_FALSE(FileExists(tmp.File("manifest.yaml")));
  EXPECT_TRUE(FileExists(tmp.File("last-failed-run/preprocess_report.csv")));
  EXPECT_THAT(testing::ReadText(tmp.File("last-failed-run/manifest.yaml")),
              HasSubstr("status: failed"));
  EXPECT_THAT(testing::ReadText(tmp.File("last-failed-run/log.txt")), HasSubstr("reading"));
}

}  // namespace
}  // namespace tsrl
