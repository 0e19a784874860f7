#pragma once
// Hourly wind at 100 m (docs/formats.md §3.4, §4): parsing Open-Meteo responses (JSON or CSV, any
// speed unit), the coverage check with short-gap filling, the synthetic series, and weather.csv.
//
// Direction is meteorological: degrees clockwise from north that the wind blows FROM. The wind
// vector (toward) is u = -s sin(theta) (east), v = -s cos(theta) (north).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/config/config.h"

namespace tsrl {

// A response as parsed, before the coverage check. Missing values are NaN.
struct RawWeather {
  std::vector<int64_t> time_min;  // local minutes since 1970-01-01 00:00
  std::vector<double> speed_ms, dir_deg;
  std::string timezone;
  std::optional<int> utc_offset_s;
  std::string speed_unit;  // as written in the source
};

struct HourlyWind {
  int64_t time_min = 0;
  double speed_ms = 0, dir_deg = 0, u_ms = 0, v_ms = 0;
  bool filled = false;
};

struct WeatherSeries {
  std::vector<HourlyWind> hours;  // every hour of [start 00:00, end 23:00], in order
  int filled = 0;
  int duplicates = 0;  // repeated time labels in the source (first kept)
};

// Converts a wind speed to m/s from an Open-Meteo unit ("m/s", "km/h", "mph"/"mp/h", "kn").
// Throws UsageError for an unknown unit.
double WindSpeedToMs(double value, const std::string& unit);
void WindVector(double speed_ms, double from_deg, double* u, double* v);
double WindFromDegrees(double u, double v);  // inverse of WindVector's direction

// Parses a JSON or CSV Open-Meteo body (detected from its first character). `source` names the
// file or URL in error messages; throws UsageError on anything malformed.
RawWeather ParseOpenMeteo(std::string_view body, const std::string& source);

// Puts the data on the hourly grid of [start, end], filling gaps of at most `max_gap_h` hours
// linearly in (u, v) (or by holding the nearest value at the ends). A longer gap is a
// UsageError naming its first missing hour.
WeatherSeries BuildHourlySeries(const RawWeather& raw, Date start, Date end, int max_gap_h,
                                const std::string& source);

// Weibull speeds (AR(1) in a Gaussian copula, so the marginal stays exactly Weibull), a diurnal
// cycle, and a randomly wandering direction; deterministic per weather.synthetic.seed.
WeatherSeries SyntheticWeather(const Config& config);

void WriteWeatherCsv(const WeatherSeries& series, const std::string& path);
// Reads weather.csv; throws UsageError naming the file and line.
WeatherSeries ReadWeatherCsv(const std::string& path);

}  // namespace tsrl
