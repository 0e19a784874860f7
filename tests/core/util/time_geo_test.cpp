#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <ctime>

#include "core/util/civil_time.h"
#include "core/util/geo.h"

namespace tsrl {
namespace {

TEST(CivilTime, DatesRoundTripAndCount) {
  Date d = *ParseIsoDate("2022-05-01");
  EXPECT_EQ(FormatIsoDate(d), "2022-05-01");
  EXPECT_EQ(*ParseIsoDate("2022-07-31") - d, 91);  // 92 days inclusive
  EXPECT_EQ(FormatIsoDate(*ParseIsoDate("2024-02-28") + 1), "2024-02-29");
  EXPECT_EQ(DateFromYmd(1970, 1, 1).days, 0);
  EXPECT_FALSE(ParseIsoDate("2022-02-30"));
  EXPECT_FALSE(ParseIsoDate("2022-5-1"));
}

TEST(CivilTime, ClockAndIsoMinutes) {
  EXPECT_EQ(*ParseClock("06:00"), 360);
  EXPECT_EQ(*ParseClock("24:00"), 1440);
  EXPECT_FALSE(ParseClock("25:00"));
  EXPECT_FALSE(ParseClock("6:0"));
  int64_t t = *ParseIsoMinute("2022-05-01T13:00");
  EXPECT_EQ(FormatIsoMinute(t), "2022-05-01T13:00");
  EXPECT_EQ(t - MinutesAtMidnight(*ParseIsoDate("2022-05-01")), 780);
}

TEST(CivilTime, LeapYearsFollowTheGregorianRules) {
  EXPECT_TRUE(IsValidYmd(2024, 2, 29));
  EXPECT_FALSE(IsValidYmd(2023, 2, 29));
  EXPECT_FALSE(IsValidYmd(1900, 2, 29));  // divisible by 100, not by 400
  EXPECT_TRUE(IsValidYmd(2000, 2, 29));
  EXPECT_FALSE(IsValidYmd(2022, 4, 31));
  EXPECT_FALSE(IsValidYmd(2022, 13, 1));
  EXPECT_FALSE(IsValidYmd(2022, 0, 1));
  EXPECT_FALSE(IsValidYmd(2022, 1, 0));
  // Days since 1970-01-01: 2000-03-01 is 30 years (7 leap days) and 60 days on.
  EXPECT_EQ(DateFromYmd(2000, 3, 1).days, 30 * 365 + 7 + 60);
  EXPECT_EQ(DateFromYmd(1969, 12, 31).days, -1);
  int y, m, d;
  YmdFromDate(Date{-1}, &y, &m, &d);
  EXPECT_EQ(y * 10000 + m * 100 + d, 19691231);
  EXPECT_EQ(FormatSlashDate(DateFromYmd(2022, 5, 1)), "2022/05/01");
}

TEST(CivilTime, MinutesBefore1970FloorToTheDayBefore) {
  EXPECT_EQ(FormatIsoMinute(-1), "1969-12-31T23:59");
  EXPECT_EQ(FormatIsoMinute(-1440), "1969-12-31T00:00");
  EXPECT_EQ(FormatIsoMinute(0), "1970-01-01T00:00");
  EXPECT_EQ(*ParseIsoMinute("1969-12-31T23:59"), -1);
}

// Bracketed with system_clock, the clock UtcNowIso reads: glibc's time() reads the coarse
// realtime clock, which can trail it by a tick and so report the second before (seen in CI).
std::time_t SystemClockSeconds() {
  return std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
}

TEST(CivilTime, UtcNowIsTheWallClockInIsoForm) {
  const std::time_t before = SystemClockSeconds();
  const std::string now = UtcNowIso();
  const std::time_t after = SystemClockSeconds();
  ASSERT_EQ(now.size(), 20u);
  EXPECT_EQ(now.back(), 'Z');
  std::tm tm{};
  ASSERT_NE(strptime(now.c_str(), "%Y-%m-%dT%H:%M:%SZ", &tm), nullptr);
  const std::time_t parsed = timegm(&tm);
  EXPECT_LE(before, parsed);
  EXPECT_LE(parsed, after);
}

TEST(Haversine, OneDegreeOfLatitudeIsRTimesPiOver180) {
  EXPECT_NEAR(HaversineM({120, 30}, {120, 31}), kEarthRadiusM * M_PI / 180, 1e-6);
  EXPECT_NEAR(HaversineM({0, 0}, {1, 0}), 111195.0797, 1e-3);
  // Beijing - Shanghai, ~1067 km.
  EXPECT_NEAR(HaversineM({116.4074, 39.9042}, {121.4737, 31.2304}) / 1000, 1067.3, 1.0);
}

TEST(Projection, IsEquirectangularAboutTheOriginAndInverts) {
  Projection proj({120.225, 30.295});
  double x, y;
  proj.ToXY({120.2, 30.3}, &x, &y);
  const double k = kEarthRadiusM * M_PI / 180;
  EXPECT_NEAR(x, k * (120.2 - 120.225) * std::cos(30.295 * M_PI / 180), 1e-9);
  EXPECT_NEAR(y, k * (30.3 - 30.295), 1e-9);
  LngLat back = proj.ToLngLat(x, y);
  EXPECT_NEAR(back.lng, 120.2, 1e-12);
  EXPECT_NEAR(back.lat, 30.3, 1e-12);
  // At city scale the planar distance agrees with haversine to well under 0.5 %.
  proj.ToXY({120.37, 30.44}, &x, &y);
  EXPECT_NEAR(std::hypot(x, y), HaversineM({120.225, 30.295}, {120.37, 30.44}),
              0.005 * std::hypot(x, y));
}

}  // namespace
}  // namespace tsrl
