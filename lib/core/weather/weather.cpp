#include "core/weather/weather.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "core/config/run_folder.h"
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/rng.h"
#include "core/util/sha256.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDegToRad = M_PI / 180.0;
// No hourly mean wind at 100 m comes near this (the strongest gust ever measured is 113 m/s).
constexpr double kMaxWindMs = 120.0;

// A wind speed (m/s) and direction (degrees) that can be physical, or NaN (missing); `where`
// names the file and line for the message.
void CheckWind(double speed_ms, double dir_deg, const std::string& where) {
  if (!std::isnan(speed_ms) && (speed_ms < 0 || speed_ms > kMaxWindMs))
    throw UsageError(where + ": wind speed " + FormatDouble(speed_ms) + " m/s is not physical " +
                     "(expected 0 to " + FormatDouble(kMaxWindMs) + " m/s; check the unit)");
  if (!std::isnan(dir_deg) && (dir_deg < 0 || dir_deg > 360))
    throw UsageError(where + ": wind direction " + FormatDouble(dir_deg) +
                     " degrees is outside [0, 360]");
}

// The unit check up front, so an unknown unit names the file.
void CheckUnit(const std::string& unit, const std::string& source) {
  try {
    WindSpeedToMs(0, unit);
  } catch (const UsageError& e) {
    throw UsageError(source + ": " + e.what());
  }
}

// "wind_speed_100m (m/s)" -> ("wind_speed_100m", "m/s").
void SplitUnit(std::string_view header, std::string* name, std::string* unit) {
  header = Trim(header);
  size_t open = header.find('(');
  if (open == std::string_view::npos) {
    *name = std::string(header);
    unit->clear();
    return;
  }
  *name = std::string(Trim(header.substr(0, open)));
  size_t close = header.rfind(')');
  *unit = std::string(Trim(header.substr(
      open + 1, close == std::string_view::npos ? std::string_view::npos : close - open - 1)));
}

RawWeather ParseJson(std::string_view body, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(body);
  } catch (const nlohmann::json::exception& e) {
    throw UsageError(source + ": malformed JSON: " + e.what());
  }
  if (j.value("error", false))
    throw UsageError(source +
                     ": Open-Meteo error: " + j.value("reason", std::string("no reason given")));
  RawWeather raw;
  try {
    raw.timezone = j.value("timezone", std::string());
    if (j.contains("utc_offset_seconds")) raw.utc_offset_s = j["utc_offset_seconds"].get<int>();
    const auto& hourly = j.at("hourly");
    const auto& units = j.at("hourly_units");
    raw.speed_unit = units.at("wind_speed_100m").get<std::string>();
    CheckUnit(raw.speed_unit, source);
    const auto& times = hourly.at("time");
    const auto& speeds = hourly.at("wind_speed_100m");
    const auto& dirs = hourly.at("wind_direction_100m");
    if (times.size() != speeds.size() || times.size() != dirs.size())
      throw UsageError(source + ": hourly arrays differ in length (time " +
                       std::to_string(times.size()) + ", wind_speed_100m " +
                       std::to_string(speeds.size()) + ", wind_direction_100m " +
                       std::to_string(dirs.size()) + ")");
    for (size_t i = 0; i < times.size(); ++i) {
      auto t = ParseIsoMinute(times[i].get<std::string>());
      if (!t)
        throw UsageError(source + ": hourly.time[" + std::to_string(i) +
                         "] is not YYYY-MM-DDTHH:MM");
      raw.time_min.push_back(*t);
      raw.speed_ms.push_back(
          speeds[i].is_null() ? kNaN : WindSpeedToMs(speeds[i].get<double>(), raw.speed_unit));
      raw.dir_deg.push_back(dirs[i].is_null() ? kNaN : dirs[i].get<double>());
      CheckWind(
          raw.speed_ms.back(), raw.dir_deg.back(),
          source + ": hourly[" + std::to_string(i) + "] (" + times[i].get<std::string>() + ")");
    }
  } catch (const nlohmann::json::exception& e) {
    throw UsageError(source +
                     ": unexpected JSON layout (need hourly.time, hourly.wind_speed_100m, "
                     "hourly.wind_direction_100m and hourly_units): " +
                     e.what());
  }
  return raw;
}

RawWeather ParseCsv(std::string_view body, const std::string& source) {
  RawWeather raw;
  std::vector<std::string> lines;
  {
    size_t start = 0;
    while (start <= body.size()) {
      size_t nl = body.find('\n', start);
      std::string_view line =
          body.substr(start, nl == std::string_view::npos ? std::string_view::npos : nl - start);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      lines.emplace_back(line);
      if (nl == std::string_view::npos) break;
      start = nl + 1;
    }
  }
  if (!lines.empty() && lines[0].rfind("\xEF\xBB\xBF", 0) == 0) lines[0].erase(0, 3);
  size_t header = 0;
  while (header < lines.size() && lines[header].rfind("time,", 0) != 0) ++header;
  if (header == lines.size())
    throw UsageError(source + ": no 'time,...' header line (not an Open-Meteo CSV)");
  // Metadata block: a header line and a values line before the data.
  if (header >= 2) {
    auto names = Split(lines[0], ','), values = Split(lines[1], ',');
    for (size_t i = 0; i < names.size() && i < values.size(); ++i) {
      if (names[i] == "timezone") raw.timezone = values[i];
      if (names[i] == "utc_offset_seconds")
        if (auto v = ParseInt(values[i])) raw.utc_offset_s = static_cast<int>(*v);
    }
  }
  auto columns = Split(lines[header], ',');
  int speed_col = -1, dir_col = -1;
  std::string dir_unit;
  for (size_t i = 0; i < columns.size(); ++i) {
    std::string name, unit;
    SplitUnit(columns[i], &name, &unit);
    if (name == "wind_speed_100m") speed_col = static_cast<int>(i), raw.speed_unit = unit;
    if (name == "wind_direction_100m") dir_col = static_cast<int>(i), dir_unit = unit;
  }
  if (speed_col < 0 || dir_col < 0)
    throw UsageError(source + ":" + std::to_string(header + 1) +
                     ": need columns wind_speed_100m and wind_direction_100m");
  if (raw.speed_unit.empty())
    throw UsageError(source + ": wind_speed_100m has no unit in its header");
  CheckUnit(raw.speed_unit, source + ":" + std::to_string(header + 1));
  for (size_t li = header + 1; li < lines.size(); ++li) {
    if (Trim(lines[li]).empty()) continue;
    auto f = Split(lines[li], ',');
    std::string where = source + ":" + std::to_string(li + 1);
    if (f.size() < columns.size())
      throw UsageError(where + ": expected " + std::to_string(columns.size()) + " fields");
    auto t = ParseIsoMinute(f[0]);
    if (!t) throw UsageError(where + ": bad time '" + f[0] + "'");
    auto missing = [](const std::string& s) {
      auto v = Trim(s);
      return v.empty() || v == "nan" || v == "NaN" || v == "null";
    };
    double speed = kNaN, dir = kNaN;
    if (!missing(f[speed_col])) {
      auto v = ParseDouble(f[speed_col]);
      if (!v) throw UsageError(where + ": bad wind_speed_100m '" + f[speed_col] + "'");
      speed = WindSpeedToMs(*v, raw.speed_unit);
    }
    if (!missing(f[dir_col])) {
      auto v = ParseDouble(f[dir_col]);
      if (!v) throw UsageError(where + ": bad wind_direction_100m '" + f[dir_col] + "'");
      dir = *v;
    }
    CheckWind(speed, dir, where);
    raw.time_min.push_back(*t);
    raw.speed_ms.push_back(speed);
    raw.dir_deg.push_back(dir);
  }
  return raw;
}

}  // namespace

double WindSpeedToMs(double value, const std::string& unit) {
  std::string u = ToLower(Trim(unit));
  if (u == "m/s" || u == "ms") return value;
  if (u == "km/h" || u == "kmh") return value / 3.6;
  if (u == "mph" || u == "mp/h") return value * 0.44704;
  if (u == "kn" || u == "kt" || u == "knots" || u == "kts") return value * 1852.0 / 3600.0;
  throw UsageError("unknown wind speed unit '" + unit + "' (known: m/s, km/h, mph, kn)");
}

void WindVector(double speed_ms, double from_deg, double* u, double* v) {
  *u = -speed_ms * std::sin(from_deg * kDegToRad);
  *v = -speed_ms * std::cos(from_deg * kDegToRad);
}

double WindFromDegrees(double u, double v) {
  if (u == 0 && v == 0) return 0;
  double deg = std::atan2(-u, -v) / kDegToRad;
  return deg < 0 ? deg + 360 : deg;
}

RawWeather ParseOpenMeteo(std::string_view body, const std::string& source) {
  size_t i = 0;
  while (i < body.size() && std::isspace(static_cast<unsigned char>(body[i]))) ++i;
  if (i == body.size()) throw UsageError(source + ": empty weather data");
  return body[i] == '{' ? ParseJson(body, source) : ParseCsv(body, source);
}

WeatherSeries BuildHourlySeries(const RawWeather& raw, Date start, Date end, int max_gap_h,
                                const std::string& source) {
  const int64_t first = MinutesAtMidnight(start), last = MinutesAtMidnight(end) + 23 * 60;
  const size_t n = static_cast<size_t>((last - first) / 60 + 1);
  WeatherSeries series;
  series.hours.resize(n);
  std::vector<bool> have(n, false);
  for (size_t i = 0; i < raw.time_min.size(); ++i) {
    int64_t t = raw.time_min[i];
    if (t < first || t > last || (t - first) % 60 != 0) continue;
    size_t k = static_cast<size_t>((t - first) / 60);
    if (have[k]) {
      ++series.duplicates;
      continue;
    }
    if (std::isnan(raw.speed_ms[i]) || std::isnan(raw.dir_deg[i])) continue;  // a gap
    HourlyWind& h = series.hours[k];
    h.speed_ms = raw.speed_ms[i];
    h.dir_deg = std::fmod(raw.dir_deg[i], 360.0);
    WindVector(h.speed_ms, h.dir_deg, &h.u_ms, &h.v_ms);
    have[k] = true;
  }
  for (size_t k = 0; k < n; ++k) series.hours[k].time_min = first + 60 * static_cast<int64_t>(k);
  if (std::none_of(have.begin(), have.end(), [](bool b) { return b; })) {
    const bool any_inside = std::any_of(raw.time_min.begin(), raw.time_min.end(), [&](int64_t t) {
      return t >= first && t <= last && (t - first) % 60 == 0;
    });
    if (any_inside)
      throw UsageError(source + ": every hour from " + FormatIsoDate(start) + " to " +
                       FormatIsoDate(end) + " has a missing (null or NaN) wind speed or " +
                       "direction; the source has no usable wind for the city's dates");
    std::string span =
        raw.time_min.empty()
            ? std::string("no hourly rows")
            : "hours " +
                  FormatIsoMinute(*std::min_element(raw.time_min.begin(), raw.time_min.end())) +
                  " to " +
                  FormatIsoMinute(*std::max_element(raw.time_min.begin(), raw.time_min.end()));
    throw UsageError(source + ": has " + span + ", none inside the city's " + FormatIsoDate(start) +
                     " to " + FormatIsoDate(end) + " (set city.start_date/end_date to match)");
  }

  for (size_t k = 0; k < n;) {
    if (have[k]) {
      ++k;
      continue;
    }
    size_t gap_end = k;
    while (gap_end < n && !have[gap_end]) ++gap_end;
    size_t len = gap_end - k;
    if (static_cast<int>(len) > max_gap_h || (k == 0 && gap_end == n)) {
      throw UsageError(source + ": hourly wind missing for " + std::to_string(len) + " h from " +
                       FormatIsoMinute(first + 60 * static_cast<int64_t>(k)) +
                       " (gaps of at most weather.max_gap_h = " + std::to_string(max_gap_h) +
                       " h are filled; the series must cover " + FormatIsoDate(start) + " to " +
                       FormatIsoDate(end) + ")");
    }
    for (size_t j = k; j < gap_end; ++j) {
      HourlyWind& h = series.hours[j];
      if (k == 0) {
        h.u_ms = series.hours[gap_end].u_ms, h.v_ms = series.hours[gap_end].v_ms;
      } else if (gap_end == n) {
        h.u_ms = series.hours[k - 1].u_ms, h.v_ms = series.hours[k - 1].v_ms;
      } else {
        double w = double(j - k + 1) / double(len + 1);
        h.u_ms = (1 - w) * series.hours[k - 1].u_ms + w * series.hours[gap_end].u_ms;
        h.v_ms = (1 - w) * series.hours[k - 1].v_ms + w * series.hours[gap_end].v_ms;
      }
      h.speed_ms = std::hypot(h.u_ms, h.v_ms);
      h.dir_deg = WindFromDegrees(h.u_ms, h.v_ms);
      h.filled = true;
      ++series.filled;
    }
    k = gap_end;
  }
  return series;
}

WeatherSeries SyntheticWeather(const Config& config) {
  const SyntheticWeatherConfig& s = config.weather.synthetic;
  Rng rng(DeriveSeed(s.seed, {HashString("synthetic-weather")}));
  const int64_t first = MinutesAtMidnight(config.city.start_date);
  const int64_t last = MinutesAtMidnight(config.city.end_date) + 23 * 60;
  const double scale = s.mean_speed_ms / std::tgamma(1.0 + 1.0 / s.weibull_shape);
  const double innovation = std::sqrt(1.0 - s.ar1 * s.ar1);
  WeatherSeries series;
  double z = rng.Normal();
  double dir = rng.Uniform(0, 360);
  for (int64_t t = first; t <= last; t += 60) {
    double p = 0.5 * std::erfc(-z / std::sqrt(2.0));
    p = std::clamp(p, 1e-12, 1 - 1e-12);
    double speed = scale * std::pow(-std::log1p(-p), 1.0 / s.weibull_shape);
    double hour = static_cast<double>(((t % 1440) + 1440) % 1440) / 60.0;
    speed *= 1.0 + s.diurnal_amplitude * std::sin(2 * M_PI * (hour - 9.0) / 24.0);  // peak 15:00
    HourlyWind h;
    h.time_min = t;
    h.speed_ms = speed;
    h.dir_deg = std::fmod(std::fmod(dir, 360.0) + 360.0, 360.0);
    WindVector(h.speed_ms, h.dir_deg, &h.u_ms, &h.v_ms);
    series.hours.push_back(h);
    z = s.ar1 * z + innovation * rng.Normal();
    dir += s.direction_step_deg * rng.Normal();
  }
  return series;
}

void WriteWeatherCsv(const WeatherSeries& series, const std::string& path) {
  std::string out = CsvHeader({"time", "wind_speed_ms", "wind_dir_deg", "u_ms", "v_ms", "filled"});
  for (const auto& h : series.hours)
    out += CsvLine()
               .Add(FormatIsoMinute(h.time_min))
               .AddFixed(h.speed_ms, 3)
               .AddFixed(h.dir_deg, 1)
               .AddFixed(h.u_ms, 4)
               .AddFixed(h.v_ms, 4)
               .Add(h.filled ? 1 : 0)
               .Finish();
  WriteFileAtomically(path, out);
}

WeatherSeries ReadWeatherCsv(const std::string& path) {
  if (!FileExists(path))
    throw UsageError("'" + path + "' not found; run tsrl fetch-weather (or --synthetic) first");
  CsvReader csv(path);
  Sha256 hash;
  csv.set_byte_observer([&hash](const char* data, size_t n) { hash.Update(data, n); });
  const std::vector<std::string> names = {"time", "wind_speed_ms", "wind_dir_deg",
                                          "u_ms", "v_ms",          "filled"};
  const std::vector<size_t> idx = RequireColumns(csv, names);
  WeatherSeries series;
  while (csv.Next()) {
    std::string where = path + ":" + std::to_string(csv.line());
    HourlyWind h;
    auto t = ParseIsoMinute(csv.field(idx[0]));
    if (!t) throw UsageError(where + ": bad time");
    h.time_min = *t;
    double* targets[4] = {&h.speed_ms, &h.dir_deg, &h.u_ms, &h.v_ms};
    for (int k = 0; k < 4; ++k) {
      auto v = ParseDouble(csv.field(idx[k + 1]));
      if (!v) throw UsageError(where + ": bad " + names[k + 1]);
      *targets[k] = *v;
    }
    CheckWind(h.speed_ms, h.dir_deg, where);
    h.filled = Trim(csv.field(idx[5])) == "1";
    if (!series.hours.empty() && h.time_min != series.hours.back().time_min + 60)
      throw UsageError(where + ": times must be consecutive hours");
    series.filled += h.filled;
    series.hours.push_back(h);
  }
  // fetch-weather recorded what it wrote in the folder's weather_manifest.yaml.
  const std::string dir = std::filesystem::path(path).parent_path().string();
  const std::string hours = ManifestValue(dir, "weather_", "hours");
  const std::string sha = ManifestValue(dir, "weather_", "weather_csv_sha256");
  if (!hours.empty() && hours != std::to_string(series.hours.size()))
    throw UsageError(path + " has " + std::to_string(series.hours.size()) + " hours, " +
                     JoinPath(dir, "weather_manifest.yaml") + " recorded " + hours +
                     ": the file was changed or truncated; rerun tsrl fetch-weather");
  if (!sha.empty() && sha != hash.HexDigest())
    throw UsageError(path + " does not match the SHA-256 recorded in " +
                     JoinPath(dir, "weather_manifest.yaml") +
                     ": the file was changed; rerun tsrl fetch-weather");
  return series;
}

}  // namespace tsrl
