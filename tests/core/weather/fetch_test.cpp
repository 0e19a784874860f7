#include "core/weather/fetch.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/weather/weather.h"
#include "support/http_server.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;
using testing::ScriptedHttpServer;
using testing::ScriptedResponse;

std::string ArchiveBody(int hours, int skip_from = -1, int skip_len = 0) {
  std::string t, s, d;
  for (int h = 0; h < hours; ++h) {
    bool skip = h >= skip_from && h < skip_from + skip_len;
    t += (h ? "," : "") + fmt::format("\"2022-05-{:02d}T{:02d}:00\"", 1 + h / 24, h % 24);
    s += (h ? "," : "") + std::string(skip ? "null" : std::to_string(2 + h % 5));
    d += (h ? "," : "") + std::string(skip ? "null" : "180");
  }
  return "{\"latitude\":30.27,\"longitude\":120.2,\"utc_offset_seconds\":28800,"
         "\"timezone\":\"Asia/Shanghai\",\"hourly_units\":{\"time\":\"iso8601\","
         "\"wind_speed_100m\":\"m/s\",\"wind_direction_100m\":\"°\"},\"hourly\":{\"time\":[" +
         t + "],\"wind_speed_100m\":[" + s + "],\"wind_direction_100m\":[" + d + "]}}";
}

FetchWeatherOptions Options(const std::string& out, const std::string& base_url) {
  FetchWeatherOptions opt;
  opt.out_dir = out;
  opt.config = LoadConfig(
      {}, {"city.start_date=2022-05-01", "city.end_date=2022-05-02", "weather.base_url=" + base_url,
           "weather.backoff_s=0.01", "weather.retries=3", "weather.timeout_s=5"});
  opt.run.command = "fetch-weather";
  return opt;
}

TEST(FetchWeather, SendsTheArchiveRequestAndWritesWeatherCsv) {
  ScriptedHttpServer server({{200, ArchiveBody(48)}});
  testing::TempDir tmp;
  FetchWeatherResult r = RunFetchWeather(Options(tmp.path(), server.base_url()));
  EXPECT_EQ(r.hours, 48);
  EXPECT_EQ(r.attempts, 1);
  ASSERT_EQ(server.requests().size(), 1u);
  std::string req = server.requests()[0];
  EXPECT_THAT(req, HasSubstr("GET /v1/archive?latitude=30.2750&longitude=120.2050"));
  EXPECT_THAT(req, HasSubstr("start_date=2022-05-01&end_date=2022-05-02"));
  EXPECT_THAT(req, HasSubstr("hourly=wind_speed_100m,wind_direction_100m&wind_speed_unit=ms"));
  EXPECT_THAT(req, HasSubstr("timezone=Asia%2FShanghai"));
  WeatherSeries s = ReadWeatherCsv(tmp.File("weather.csv"));
  ASSERT_EQ(s.hours.size(), 48u);
  EXPECT_NEAR(s.hours[0].v_ms, 2, 1e-9);  // from the south: blows north
  EXPECT_TRUE(FileExists(tmp.File("weather_manifest.yaml")));
}

TEST(FetchWeather, RerunUsesTheCachedResponse) {
  ScriptedHttpServer server({{200, ArchiveBody(48)}});
  testing::TempDir tmp;
  RunFetchWeather(Options(tmp.path(), server.base_url()));
  FetchWeatherResult again = RunFetchWeather(Options(tmp.path(), server.base_url()));
  EXPECT_TRUE(again.from_cache);
  EXPECT_EQ(server.requests().size(), 1u);
  FetchWeatherOptions refresh = Options(tmp.path(), server.base_url());
  refresh.refresh = true;
  RunFetchWeather(refresh);
  EXPECT_EQ(server.requests().size(), 2u);
}

TEST(FetchWeather, RetriesAfterServerErrorsAndNetworkFailures) {
  ScriptedHttpServer server({{503, "{\"error\":true,\"reason\":\"busy\"}"},
                             {200, "", "text/plain", /*drop_connection=*/true},
                             {200, ArchiveBody(48)}});
  testing::TempDir tmp;
  FetchWeatherResult r = RunFetchWeather(Options(tmp.path(), server.base_url()));
  EXPECT_EQ(r.attempts, 3);
  EXPECT_EQ(r.hours, 48);
}

TEST(FetchWeather, GivesUpAfterTheConfiguredRetries) {
  ScriptedHttpServer server({{500, "oops"}});
  testing::TempDir tmp;
  try {
    RunFetchWeather(Options(tmp.path(), server.base_url()));
    FAIL();
  } catch (const RuntimeError& e) {
    EXPECT_THAT(e.what(), HasSubstr("after 4 attempts"));
    EXPECT_THAT(e.what(), HasSubstr("HTTP 500"));
  }
  EXPECT_EQ(server.requests().size(), 4u);
}

TEST(FetchWeather, AStalledServerIsGivenUpAfterTheTimeoutAndTheMessageSaysHowLong) {
  ScriptedResponse stalled;
  stalled.hang = true;
  ScriptedHttpServer server({stalled});
  testing::TempDir tmp;
  FetchWeatherOptions opt = Options(tmp.path(), server.base_url());
  opt.config.weather.timeout_s = 1;
  opt.config.weather.retries = 1;
  auto start = std::chrono::steady_clock::now();
  try {
    RunFetchWeather(opt);
    FAIL();
  } catch (const RuntimeError& e) {
    EXPECT_THAT(e.what(), HasSubstr("after 2 attempts in "));
    EXPECT_THAT(e.what(), HasSubstr("weather.timeout_s = 1 s"));
  }
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 10);  // two 1 s stalls and a 0.01 s back-off, not minutes
}

TEST(FetchWeather, DefaultsGiveUpOnAHangingServerWithinTwoMinutes) {
  Config c = LoadConfig({}, {});
  const WeatherConfig& w = c.weather;
  double worst = (w.retries + 1) * w.timeout_s;
  for (int k = 0; k < w.retries; ++k) worst += w.backoff_s * (1 << k);
  EXPECT_LE(worst, 120);
}

TEST(FetchWeather, ClientErrorReportsOpenMeteosReasonWithoutRetrying) {
  ScriptedHttpServer server(
      {{400, "{\"error\":true,\"reason\":\"Parameter 'start_date' is out of range\"}"}});
  testing::TempDir tmp;
  try {
    RunFetchWeather(Options(tmp.path(), server.base_url()));
    FAIL();
  } catch (const RuntimeError& e) {
    EXPECT_THAT(e.what(), HasSubstr("HTTP 400: Parameter 'start_date' is out of range"));
  }
  EXPECT_EQ(server.requests().size(), 1u);
  EXPECT_FALSE(FileExists(tmp.File("weather.csv")));
}

TEST(FetchWeather, MalformedBodyIsARuntimeErrorAndIsNotCached) {
  ScriptedHttpServer server({{200, "{\"hourly\": {\"time\": [1,"}});
  testing::TempDir tmp;
  EXPECT_THROW(RunFetchWeather(Options(tmp.path(), server.base_url())), RuntimeError);
  EXPECT_FALSE(FileExists(tmp.File("weather_cache")));
}

TEST(FetchWeather, ShortGapIsFilledAndCountedLongGapIsAnError) {
  {
    ScriptedHttpServer server({{200, ArchiveBody(48, 20, 2)}});
    testing::TempDir tmp;
    FetchWeatherResult r = RunFetchWeather(Options(tmp.path(), server.base_url()));
    EXPECT_EQ(r.filled, 2);
    EXPECT_EQ(ReadWeatherCsv(tmp.File("weather.csv")).filled, 2);
  }
  {
    ScriptedHttpServer server({{200, ArchiveBody(48, 20, 5)}});
    testing::TempDir tmp;
    try {
      RunFetchWeather(Options(tmp.path(), server.base_url()));
      FAIL();
    } catch (const UsageError& e) {
      EXPECT_THAT(e.what(), HasSubstr("missing for 5 h from 2022-05-01T20:00"));
    }
  }
}

TEST(FetchWeather, FromFileAndSyntheticWriteTheSameFormat) {
  testing::TempDir tmp, downloads;
  testing::WriteText(downloads.File("dl.json"), ArchiveBody(48));
  FetchWeatherOptions opt = Options(tmp.path(), "http://127.0.0.1:9");
  opt.from_file = downloads.File("dl.json");
  EXPECT_EQ(RunFetchWeather(opt).hours, 48);
  opt.from_file.clear();
  opt.synthetic = true;
  EXPECT_EQ(RunFetchWeather(opt).hours, 48);
  EXPECT_EQ(ReadWeatherCsv(tmp.File("weather.csv")).hours.size(), 48u);
}

}  // namespace
}  // namespace tsrl
