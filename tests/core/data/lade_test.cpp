#include "core/data/lade.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/util/error.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;

Config QuirksConfig() {
  return LoadConfig({}, {"city.start_date=2022-05-01", "city.end_date=2022-05-03"});
}

const LadeOrder* Find(const LadeReadResult& r, const std::string& id) {
  for (const auto& o : r.orders)
    if (o.order_id == id) return &o;
  return nullptr;
}

// tests/fixtures/lade_quirks.csv: every row's fate is spelled out here.
TEST(ReadLade, CountsEveryRowUnderExactlyOneFate) {
  RowReport report;
  LadeReadResult r = ReadLade(testing::FixturePath("lade_quirks.csv"), QuirksConfig(), &report);
  EXPECT_EQ(r.rows_read, 16);  // the blank line is not a row
  EXPECT_EQ(r.orders.size(), 6u);
  EXPECT_EQ(report.Count("bad_lng"), 1);
  EXPECT_EQ(report.Count("bad_lat"), 1);
  EXPECT_EQ(report.Count("bad_accept_time"), 1);
  EXPECT_EQ(report.Count("bad_delivery_time"), 1);
  EXPECT_EQ(report.Count("bad_ds"), 1);
  EXPECT_EQ(report.Count("too_few_fields"), 1);
  EXPECT_EQ(report.Count("malformed_csv"), 1);
  EXPECT_EQ(report.Total(RowFate::kRejected), 7);
  EXPECT_EQ(report.Count("outside_date_range"), 1);
  EXPECT_EQ(report.Count("outside_bbox"), 2);  // one far away, one near-zero GPS
  EXPECT_EQ(report.Total(RowFate::kFiltered), 3);
  EXPECT_EQ(r.rows_read, static_cast<int64_t>(r.orders.size()) + report.Total(RowFate::kRejected) +
                             report.Total(RowFate::kFiltered));
  EXPECT_EQ(report.Count("missing_accept_gps"), 2);
  EXPECT_EQ(report.Count("accept_not_on_ds_day"), 1);
  // First line of each reason (header is line 1).
  for (const auto& e : report.entries()) {
    if (e.reason == "bad_lng") {
      EXPECT_EQ(e.first_line, 6);
    }
    if (e.reason == "malformed_csv") {
      EXPECT_EQ(e.first_line, 12);
    }
    if (e.reason == "outside_bbox") {
      EXPECT_EQ(e.first_line, 14);
    }
  }
}

TEST(ReadLade, ParsesQuotedFieldsBomCrlfAndBothDsWidths) {
  RowReport report;
  LadeReadResult r = ReadLade(testing::FixturePath("lade_quirks.csv"), QuirksConfig(), &report);
  const LadeOrder* plain = Find(r, "1");
  ASSERT_TRUE(plain);  // the first data row, right after the BOM'd header
  EXPECT_EQ(FormatIsoDate(plain->date), "2022-05-01");
  EXPECT_EQ(plain->accept_min, 540);
  EXPECT_EQ(plain->delivery_min, 640);
  EXPECT_EQ(plain->stop.lng, 120.2);
  EXPECT_EQ(plain->accept_gps.lat, 30.28);
  const LadeOrder* quoted = Find(r, "2");  // "2", "120.25000", 3-digit ds 501
  ASSERT_TRUE(quoted);
  EXPECT_EQ(FormatIsoDate(quoted->date), "2022-05-01");
  EXPECT_EQ(quoted->stop.lat, 30.35);
  EXPECT_EQ(quoted->accept_min, 600);
  const LadeOrder* nan_gps = Find(r, "3");
  ASSERT_TRUE(nan_gps);
  EXPECT_TRUE(std::isnan(nan_gps->accept_gps.lng));
  const LadeOrder* empty_gps = Find(r, "4");
  ASSERT_TRUE(empty_gps);
  EXPECT_TRUE(std::isnan(empty_gps->accept_gps.lat));
  const LadeOrder* next_day = Find(r, "15");
  ASSERT_TRUE(next_day);
  EXPECT_EQ(next_day->delivery_min, 1440 + 120);  // 05-04 02:00 on the clock of ds 05-03
  const LadeOrder* day_before = Find(r, "16");
  ASSERT_TRUE(day_before);
  EXPECT_EQ(day_before->accept_min, -60);  // 04-30 23:00 on the clock of ds 05-01
}

TEST(ReadLade, ARepeatedOrderIdKeepsTheFirstRowAndCountsTheRepeat) {
  RowReport report;
  LadeReadResult r = ReadLade(testing::FixturePath("lade_duplicates.csv"), QuirksConfig(), &report);
  EXPECT_EQ(r.rows_read, 3);
  ASSERT_EQ(r.orders.size(), 2u);
  EXPECT_EQ(report.Count("duplicate_order_id"), 1);
  EXPECT_EQ(report.Total(RowFate::kRejected), 1);
  const LadeOrder* first = Find(r, "A1");
  ASSERT_NE(first, nullptr);
  EXPECT_EQ(first->accept_min, 9 * 60);  // the first row's values, not the repeat's 11:00
  EXPECT_EQ(first->line, 2);
  for (const auto& e : report.entries()) {
    if (e.reason == "duplicate_order_id") {
      EXPECT_EQ(e.first_line, 4);
    }
  }
}

TEST(ReadLade, MissingRequiredColumnIsAUsageErrorNamingIt) {
  RowReport report;
  try {
    ReadLade(testing::FixturePath("lade_missing_column.csv"), QuirksConfig(), &report);
    FAIL() << "expected UsageError";
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing required columns accept_gps_lat, delivery_time"));
    EXPECT_THAT(e.what(), HasSubstr("lade_missing_column.csv:1"));
  }
}

TEST(ParseLadeTime, AcceptsSecondsOptionalAndPicksTheNearestYear) {
  Date anchor = *ParseIsoDate("2022-01-01");
  double m;
  ASSERT_TRUE(ParseLadeTime("12-31 23:00:00", anchor, &m));  // the evening before
  EXPECT_EQ(m, -60);
  ASSERT_TRUE(ParseLadeTime("01-01 08:30", anchor, &m));
  EXPECT_EQ(m, 510);
  EXPECT_FALSE(ParseLadeTime("01-01 8:30:00", anchor, &m));
  EXPECT_FALSE(ParseLadeTime("02-30 08:30:00", anchor, &m));
  EXPECT_FALSE(ParseLadeTime("", anchor, &m));
}

TEST(ParseLadeDs, ReadsThreeAndFourDigitForms) {
  Date start = *ParseIsoDate("2022-08-01"), end = *ParseIsoDate("2022-10-31");
  Date d;
  ASSERT_TRUE(ParseLadeDs("0925", start, end, &d));
  EXPECT_EQ(FormatIsoDate(d), "2022-09-25");
  ASSERT_TRUE(ParseLadeDs("925", start, end, &d));
  EXPECT_EQ(FormatIsoDate(d), "2022-09-25");
  EXPECT_FALSE(ParseLadeDs("1332", start, end, &d));
  EXPECT_FALSE(ParseLadeDs("92", start, end, &d));
}

// Real LaDe rows (../shared/data/lade), when present.
TEST(ReadLadeReal, ShanghaiMayRowsKeepTheOnesInsideTheBox) {
  std::string dir = testing::SharedDataDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data not present";
  Config c = LoadConfig({"shanghai"}, {"city.start_date=2022-05-01", "city.end_date=2022-05-15"});
  RowReport report;
  LadeReadResult r = ReadLade(dir + "/lade/delivery_sh_0501-0515_lade17.csv", c, &report);
  EXPECT_EQ(r.rows_read, 5457);
  EXPECT_EQ(r.orders.size(), 3230u);  // SOURCE.md: 3,230 rows inside the paper's Shanghai box
  EXPECT_EQ(report.Total(RowFate::kRejected), 0);
  EXPECT_EQ(report.Count("outside_bbox"), 5457 - 3230);
}

TEST(ReadLadeReal, PandasRewrittenFileWithIntegerDs) {
  std::string dir = testing::SharedDataDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data not present";
  Config c = LoadConfig({"shanghai"}, {});  // Aug-Oct: 23 of the 50 rows
  RowReport report;
  LadeReadResult r = ReadLade(dir + "/lade/delivery_sh_first50.csv", c, &report);
  EXPECT_EQ(r.rows_read, 50);
  EXPECT_EQ(r.orders.size(), 23u);
  EXPECT_EQ(report.Total(RowFate::kRejected), 0);
  EXPECT_EQ(report.Count("outside_date_range"), 27);
}

TEST(ReadLadeReal, JilinRowsWithNanGps) {
  std::string dir = testing::SharedDataDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data not present";
  Config c = LoadConfig({}, {"city.bbox=[43.8, 43.9, 126.5, 126.6]", "city.start_date=2022-05-19",
                             "city.end_date=2022-09-26"});
  RowReport report;
  LadeReadResult r = ReadLade(dir + "/lade/delivery_jl_first30.csv", c, &report);
  EXPECT_EQ(r.rows_read, 30);
  EXPECT_EQ(report.Total(RowFate::kRejected), 0);
  EXPECT_GT(report.Count("missing_accept_gps"), 0);
  EXPECT_EQ(r.orders.size() + report.Total(RowFate::kFiltered), 30u);
}

TEST(ReadLadeReal, ModifiedTimeFormatIsRejectedAndCounted) {
  std::string dir = testing::SharedDataDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data not present";
  Config c = LoadConfig({"shanghai"}, {"city.start_date=2022-05-01", "city.end_date=2022-05-15"});
  RowReport report;
  LadeReadResult r = ReadLade(dir + "/lade/delivery_sh_2026-05-01_15.csv", c, &report);
  EXPECT_EQ(r.rows_read, 5457);
  EXPECT_EQ(report.Count("bad_accept_time"), 5457);  // "2026/5/11 11:27" is not LaDe's format
}

}  // namespace
}  // namespace tsrl
