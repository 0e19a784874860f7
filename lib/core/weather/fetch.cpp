#include "core/weather/fetch.h"

#include <fmt/format.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/sha256.h"
#include "core/util/strings.h"
#include "core/weather/http.h"
#include "core/weather/weather.h"

namespace tsrl {

namespace {

std::string ReasonFromBody(const std::string& body) {
  try {
    auto j = nlohmann::json::parse(body);
    if (j.contains("reason")) return j["reason"].get<std::string>();
  } catch (const std::exception&) {
  }
  std::string text(Trim(body.substr(0, 200)));
  return text.empty() ? "no reason given" : text;
}

// Sleeps `seconds`, waking early (and throwing Interrupted) on SIGINT/SIGTERM/SIGHUP.
void InterruptibleSleep(double seconds) {
  auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    CheckInterrupt();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

// Fetches `url` with retries on 5xx, 429 and network errors. Returns the body of a 200.
std::string FetchWithRetries(const std::string& url, const WeatherConfig& w, int* attempts) {
  const auto start = std::chrono::steady_clock::now();
  std::string last_error;
  for (int attempt = 0; attempt <= w.retries; ++attempt) {
    if (attempt > 0) {
      double delay = w.backoff_s * (1 << std::min(attempt - 1, 20));
      log::Warn("{}; retry {}/{} in {:.1f} s", last_error, attempt, w.retries, delay);
      InterruptibleSleep(delay);
    }
    *attempts = attempt + 1;
    HttpResponse r = HttpGet(url, w.timeout_s);
    if (!r.transport_ok()) {
      last_error = "network error: " + r.error;
      continue;
    }
    if (r.status == 200) return r.body;
    if (r.status >= 500 || r.status == 429) {
      last_error = "HTTP " + std::to_string(r.status) + " (" + ReasonFromBody(r.body) + ")";
      continue;
    }
    throw RuntimeError("Open-Meteo rejected the request with HTTP " + std::to_string(r.status) +
                       ": " + ReasonFromBody(r.body) + " (" + url + ")");
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  throw RuntimeError("giving up on " + url + " after " + std::to_string(w.retries + 1) +
                     " attempts in " + FormatFixed(seconds, 0) +
                     " s (weather.timeout_s = " + FormatDouble(w.timeout_s) +
                     " s per stalled attempt, weather.retries = " + std::to_string(w.retries) +
                     "); last: " + last_error);
}

}  // namespace

std::string OpenMeteoArchiveUrl(const Config& c) {
  LngLat centre = c.city.bbox.Centre();
  const std::string coords =
      fmt::format("latitude={:.4f}&longitude={:.4f}", centre.lat, centre.lng);
  std::string base = c.weather.base_url;
  while (!base.empty() && base.back() == '/') base.pop_back();
  return base + "/v1/archive?" + coords + "&start_date=" + FormatIsoDate(c.city.start_date) +
         "&end_date=" + FormatIsoDate(c.city.end_date) +
         "&hourly=wind_speed_100m,wind_direction_100m&wind_speed_unit=ms&timezone=" +
         UrlEncode(c.city.timezone);
}

FetchWeatherResult RunFetchWeather(const FetchWeatherOptions& opt) {
  const Config& config = opt.config;
  int sources = (opt.synthetic ? 1 : 0) + (opt.from_file.empty() ? 0 : 1);
  if (sources > 1)
    throw UsageError("fetch-weather takes at most one of --from-file and --synthetic");
  if (opt.out_dir.empty()) throw UsageError("fetch-weather needs --out DIR (the city folder)");
  RunInfo run = opt.run;
  if (opt.synthetic)
    run.seeds["weather.synthetic.seed"] = std::to_string(config.weather.synthetic.seed);
  RunFolder folder(opt.out_dir, config, run, RunFolderOptions::Staged("weather_", {"preprocess"}));

  FetchWeatherResult result;
  WeatherSeries series;
  if (opt.synthetic) {
    result.source = "synthetic";
    series = SyntheticWeather(config);
  } else {
    std::string body, source;
    if (!opt.from_file.empty()) {
      source = opt.from_file;
      body = ReadFile(opt.from_file);
    } else {
      source = OpenMeteoArchiveUrl(config);
      std::string cache_dir = JoinPath(opt.out_dir, "weather_cache");
      std::string cache = JoinPath(cache_dir, Sha256Hex(source).substr(0, 16) + ".raw");
      if (!opt.refresh && FileExists(cache)) {
        body = ReadFile(cache);
        result.from_cache = true;
        log::Info("using the cached response {} (--refresh refetches)", cache);
      } else {
        log::Info("GET {}", source);
        body = FetchWithRetries(source, config.weather, &result.attempts);
        try {
          ParseOpenMeteo(body, source);
        } catch (const UsageError& e) {
          throw RuntimeError(std::string("Open-Meteo returned an unusable body: ") + e.what());
        }
        EnsureDirectory(cache_dir);
        WriteFileAtomically(cache, body);
      }
    }
    result.source = source;
    RawWeather raw = ParseOpenMeteo(body, source);
    if (!raw.timezone.empty() && raw.timezone != config.city.timezone)
      log::Warn("{} is in time zone {}, the city in {}; its hour labels are used as local time",
                source, raw.timezone, config.city.timezone);
    series = BuildHourlySeries(raw, config.city.start_date, config.city.end_date,
                               config.weather.max_gap_h, source);
  }
  WriteWeatherCsv(series, folder.Path("weather.csv"));
  result.hours = static_cast<int>(series.hours.size());
  result.filled = series.filled;
  result.duplicates = series.duplicates;
  double sum = 0;
  for (const auto& h : series.hours) sum += h.speed_ms;
  result.mean_speed_ms = series.hours.empty() ? 0 : sum / series.hours.size();
  if (series.filled) log::Info("filled {} missing hour(s) by interpolation", series.filled);
  if (series.duplicates) log::Info("ignored {} repeated hour label(s)", series.duplicates);
  // Recorded so every reader of weather.csv can tell a damaged or truncated file.
  folder.Complete({{"source", result.source},
                   {"hours", std::to_string(result.hours)},
                   {"filled_hours", std::to_string(result.filled)},
                   {"weather_csv_sha256", Sha256OfFile(folder.Path("weather.csv"))}});
  return result;
}

}  // namespace tsrl
