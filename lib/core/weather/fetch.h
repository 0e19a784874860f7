#pragma once
// `tsrl fetch-weather`: the Open-Meteo archive request (or a downloaded file, or the synthetic
// series) -> weather.csv in the city folder.

#include <string>

#include "core/config/config.h"
#include "core/config/run_folder.h"

namespace tsrl {

struct FetchWeatherOptions {
  std::string out_dir;
  std::string from_file;  // a downloaded Open-Meteo JSON or CSV
  bool synthetic = false;
  bool refresh = false;  // ignore the raw-response cache
  Config config;         // weather.base_url, retries, ... and the city's dates and bbox
  RunInfo run;
};

struct FetchWeatherResult {
  std::string source;  // URL, file or "synthetic"
  bool from_cache = false;
  int attempts = 0;
  int hours = 0, filled = 0, duplicates = 0;
  double mean_speed_ms = 0;
};

FetchWeatherResult RunFetchWeather(const FetchWeatherOptions& options);

// The archive URL for the config's bbox centre and dates.
std::string OpenMeteoArchiveUrl(const Config& config);

}  // namespace tsrl
