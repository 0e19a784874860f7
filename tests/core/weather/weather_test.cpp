#include "core/weather/weather.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/util/error.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;

TEST(WindUnits, ConvertEveryOpenMeteoUnitToMetresPerSecond) {
  EXPECT_DOUBLE_EQ(WindSpeedToMs(10, "m/s"), 10);
  EXPECT_DOUBLE_EQ(WindSpeedToMs(36, "km/h"), 10);
  EXPECT_NEAR(WindSpeedToMs(10, "mph"), 4.4704, 1e-12);
  EXPECT_NEAR(WindSpeedToMs(10, "mp/h"), 4.4704, 1e-12);
  EXPECT_NEAR(WindSpeedToMs(10, "kn"), 5.14444, 1e-5);
  EXPECT_THROW(WindSpeedToMs(1, "furlongs"), UsageError);
}

// Meteorological convention: the direction the wind blows FROM.
TEST(WindVector, PointsWhereTheWindBlowsTo) {
  double u, v;
  WindVector(5, 0, &u, &v);  // from the north -> blows south
  EXPECT_NEAR(u, 0, 1e-12);
  EXPECT_NEAR(v, -5, 1e-12);
  WindVector(5, 90, &u, &v);  // from the east -> blows west
  EXPECT_NEAR(u, -5, 1e-12);
  EXPECT_NEAR(v, 0, 1e-12);
  WindVector(2, 225, &u, &v);  // from the south-west -> north-east
  EXPECT_NEAR(u, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(v, std::sqrt(2.0), 1e-12);
  for (double deg : {0.0, 45.0, 180.0, 271.0, 359.0}) {
    WindVector(3, deg, &u, &v);
    EXPECT_NEAR(WindFromDegrees(u, v), deg, 1e-9);
  }
}

std::string JsonBody(const std::vector<std::string>& times, const std::vector<std::string>& speeds,
                     const std::string& unit = "km/h") {
  std::string t, s, d;
  for (size_t i = 0; i < times.size(); ++i) {
    t += (i ? "," : "") + std::string("\"") + times[i] + "\"";
    s += (i ? "," : "") + speeds[i];
    d += (i ? "," : "") + std::string(speeds[i] == "null" ? "null" : "90");
  }
  return "{\"latitude\":30.27,\"longitude\":120.2,\"utc_offset_seconds\":28800,\"timezone\":\"Asia/"
         "Shanghai\","
         "\"hourly_units\":{\"time\":\"iso8601\",\"wind_speed_100m\":\"" +
         unit + "\",\"wind_direction_100m\":\"°\"},\"hourly\":{\"time\":[" + t +
         "],\"wind_speed_100m\":[" + s + "],\"wind_direction_100m\":[" + d + "]}}";
}

std::vector<std::string> DayHours(const std::string& date) {
  std::vector<std::string> out;
  for (int h = 0; h < 24; ++h)
    out.push_back(date + "T" + (h < 10 ? "0" : "") + std::to_string(h) + ":00");
  return out;
}

TEST(OpenMeteoJson, ReadsUnitsFromTheResponse) {
  auto times = DayHours("2022-05-01");
  std::vector<std::string> speeds(24, "36");
  RawWeather raw = ParseOpenMeteo(JsonBody(times, speeds, "km/h"), "test");
  ASSERT_EQ(raw.time_min.size(), 24u);
  EXPECT_DOUBLE_EQ(raw.speed_ms[0], 10);
  EXPECT_EQ(raw.timezone, "Asia/Shanghai");
  EXPECT_EQ(*raw.utc_offset_s, 28800);
  EXPECT_DOUBLE_EQ(raw.dir_deg[3], 90);
}

TEST(OpenMeteoJson, ErrorAndMalformedBodiesAreUsageErrors) {
  EXPECT_THAT(
      [] {
        try {
          ParseOpenMeteo("{\"error\":true,\"reason\":\"Cannot initialize WeatherVariable\"}",
                         "resp");
        } catch (const UsageError& e) {
          return std::string(e.what());
        }
        return std::string();
      }(),
      HasSubstr("Cannot initialize WeatherVariable"));
  EXPECT_THROW(ParseOpenMeteo("{\"hourly\": [1,2", "resp"), UsageError);
  EXPECT_THROW(ParseOpenMeteo("{\"hourly\": {}}", "resp"), UsageError);
  EXPECT_THROW(ParseOpenMeteo("   ", "resp"), UsageError);
}

TEST(HourlySeries, FillsShortGapsLinearlyInUvAndCountsThem) {
  auto times = DayHours("2022-05-01");
  std::vector<std::string> speeds(24, "36");
  speeds[5] = "null";  // a null value
  speeds[6] = "null";
  times.erase(times.begin() + 10);  // an absent hour
  speeds.erase(speeds.begin() + 10);
  speeds[8] = "72";  // 20 m/s before the absent hour 10 ... (index shift: hour 8)
  RawWeather raw = ParseOpenMeteo(JsonBody(times, speeds), "test");
  Date d = *ParseIsoDate("2022-05-01");
  WeatherSeries s = BuildHourlySeries(raw, d, d, 3, "test");
  ASSERT_EQ(s.hours.size(), 24u);
  EXPECT_EQ(s.filled, 3);
  EXPECT_TRUE(s.hours[5].filled);
  EXPECT_TRUE(s.hours[10].filled);
  EXPECT_FALSE(s.hours[9].filled);
  // Hours 4 and 7 both blow at 10 m/s from the east, so the fill is 10 m/s from the east.
  EXPECT_NEAR(s.hours[5].speed_ms, 10, 1e-9);
  EXPECT_NEAR(s.hours[5].u_ms, -10, 1e-9);
  EXPECT_NEAR(s.hours[6].dir_deg, 90, 1e-9);
}

TEST(HourlySeries, LongGapsAndMissingDaysAreErrorsNamingTheHour) {
  auto times = DayHours("2022-05-01");
  std::vector<std::string> speeds(24, "36");
  for (int h = 12; h < 16; ++h) speeds[h] = "null";
  RawWeather raw = ParseOpenMeteo(JsonBody(times, speeds), "resp");
  Date d = *ParseIsoDate("2022-05-01");
  try {
    BuildHourlySeries(raw, d, d, 3, "resp");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing for 4 h from 2022-05-01T12:00"));
  }
  EXPECT_NO_THROW(BuildHourlySeries(raw, d, d, 4, "resp"));
  EXPECT_THROW(BuildHourlySeries(raw, d, d + 1, 3, "resp"), UsageError);  // a whole day missing
}

TEST(OpenMeteoCsv, ReadsTheMetadataBlockAndTheUnitInTheHeader) {
  std::string csv =
      "latitude,longitude,elevation,utc_offset_seconds,timezone,timezone_abbreviation\n"
      "30.27,120.2,10.0,28800,Asia/Shanghai,CST\n\n"
      "time,wind_speed_10m (kn),wind_speed_100m (kn),wind_direction_100m (°)\n"
      "2022-05-01T00:00,1,10,360\n2022-05-01T01:00,2,,0\n";
  RawWeather raw = ParseOpenMeteo(csv, "f.csv");
  ASSERT_EQ(raw.time_min.size(), 2u);
  EXPECT_NEAR(raw.speed_ms[0], 5.14444, 1e-5);  // the 100 m column, not the 10 m one
  EXPECT_TRUE(std::isnan(raw.speed_ms[1]));
  EXPECT_EQ(raw.timezone, "Asia/Shanghai");
  EXPECT_EQ(*raw.utc_offset_s, 28800);
  EXPECT_THROW(ParseOpenMeteo("time,foo (m/s)\n2022-05-01T00:00,1\n", "g.csv"), UsageError);
}

TEST(OpenMeteoCsv, RealDownloadsParseGapFree) {
  std::string dir = testing::SharedDataDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data not present";
  RawWeather a =
      ParseOpenMeteo(testing::ReadText(dir + "/weather/open-meteo-47.56N92.52W440m.csv"), "a");
  EXPECT_EQ(a.time_min.size(), 8784u);
  EXPECT_EQ(a.speed_unit, "m/s");
  EXPECT_EQ(a.timezone, "America/Chicago");
  EXPECT_DOUBLE_EQ(a.speed_ms[0], 1.32);
  EXPECT_DOUBLE_EQ(a.dir_deg[0], 279);
  WeatherSeries s =
      BuildHourlySeries(a, *ParseIsoDate("2024-01-01"), *ParseIsoDate("2024-12-31"), 3, "a");
  EXPECT_EQ(s.hours.size(), 8784u);
  EXPECT_EQ(s.filled, 0);
  RawWeather b =
      ParseOpenMeteo(testing::ReadText(dir + "/weather/open-meteo-44.04N95.20W438m.csv"), "b");
  EXPECT_EQ(b.time_min.size(), 8808u);
  EXPECT_DOUBLE_EQ(b.speed_ms[0], 10.15);  // wind_speed_100m, not wind_speed_10m (5.46)
  EXPECT_DOUBLE_EQ(b.dir_deg[0], 148);
}

TEST(SyntheticWeather, IsWeibullWithTheConfiguredMeanAndDeterministic) {
  Config c = LoadConfig({}, {"city.start_date=2020-01-01", "city.end_date=2029-12-31"});
  WeatherSeries a = SyntheticWeather(c), b = SyntheticWeather(c);
  ASSERT_EQ(a.hours.size(), b.hours.size());
  double sum = 0;
  for (size_t i = 0; i < a.hours.size(); ++i) {
    ASSERT_EQ(a.hours[i].u_ms, b.hours[i].u_ms);
    ASSERT_GE(a.hours[i].speed_ms, 0);
    sum += a.hours[i].speed_ms;
  }
  EXPECT_NEAR(sum / a.hours.size(), 5.5, 0.25);
  // Persistence: consecutive hours are strongly correlated.
  double num = 0, den = 0, mean = sum / a.hours.size();
  for (size_t i = 1; i < a.hours.size(); ++i) {
    num += (a.hours[i].speed_ms - mean) * (a.hours[i - 1].speed_ms - mean);
    den += (a.hours[i].speed_ms - mean) * (a.hours[i].speed_ms - mean);
  }
  EXPECT_GT(num / den, 0.7);
  Config other = LoadConfig({}, {"weather.synthetic.seed=9"});
  EXPECT_NE(SyntheticWeather(other).hours[0].u_ms,
            SyntheticWeather(LoadConfig({}, {})).hours[0].u_ms);
}

TEST(WeatherCsv, RoundTrips) {
  testing::TempDir tmp;
  Config c = LoadConfig({}, {"city.end_date=2022-05-02"});
  WeatherSeries s = SyntheticWeather(c);
  WriteWeatherCsv(s, tmp.File("weather.csv"));
  WeatherSeries back = ReadWeatherCsv(tmp.File("weather.csv"));
  ASSERT_EQ(back.hours.size(), 48u);
  EXPECT_NEAR(back.hours[7].u_ms, s.hours[7].u_ms, 1e-4);
  EXPECT_EQ(testing::ReadCsvRows(tmp.File("weather.csv"))[0],
            (std::vector<std::string>{"time", "wind_speed_ms", "wind_dir_deg", "u_ms", "v_ms",
                                      "filled"}));
}

}  // namespace
}  // namespace tsrl
