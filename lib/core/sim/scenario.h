#pragma once
// The inputs of one episode (one day, one seed): the day's orders, the sensing tasks drawn from
// (day, seed), and the wind at every micro step. Identical for every method under the same seed.

#include <memory>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/data/city.h"
#include "core/sim/types.h"
#include "core/weather/weather.h"

namespace tsrl {

struct SimOrder {
  const CityOrder* source = nullptr;  // id and coordinates for traces
  Vec2 pos;
  double release_min = 0, deadline_min = 0;  // minutes after local midnight
};

struct SensingTask {
  int id = 0;
  Vec2 pos;
  LngLat lnglat;
  double window_start = 0, window_end = 0;  // minutes after local midnight
};

struct DayScenario {
  Date date;
  uint64_t seed = 0;
  std::vector<SimOrder> orders;  // released by episode end, in release order
  std::vector<SensingTask> tasks;
  std::vector<Vec2> wind_mpm;  // wind (toward) at the start of each micro step, m/min
  std::vector<Vec2> wind_ms;   // the same in m/s, for traces
  LngLat depot;
};

// Hourly u/v interpolated linearly in time (docs/model.md §4.1); clamped at the ends of the series.
class WindField {
 public:
  explicit WindField(const WeatherSeries& series);
  // Wind vector (toward) in m/s at local minute `abs_min` since 1970-01-01.
  Vec2 At(double abs_min) const;
  bool Covers(Date date) const;

 private:
  int64_t first_ = 0;
  std::vector<Vec2> hourly_;
};

// Builds DayScenarios for a city. Thread-safe (const) once constructed.
class ScenarioSource {
 public:
  ScenarioSource(const Config& config, std::shared_ptr<const City> city,
                 std::shared_ptr<const WeatherSeries> weather);
  // Loads orders.csv, days.csv, meta.yaml and weather.csv from a city folder.
  static ScenarioSource FromCityFolder(const Config& config, const std::string& dir);

  DayScenario Make(Date date, uint64_t seed) const;
  // Days of a split, optionally the first `limit` (0 = all).
  std::vector<Date> Days(DaySplit split, int limit = 0) const;
  const City& city() const { return *city_; }
  const Config& config() const { return config_; }

 private:
  Config config_;
  std::shared_ptr<const City> city_;
  std::shared_ptr<const WeatherSeries> weather_;
  WindField wind_;
};

// Sensing tasks of (date, seed), docs/model.md §2.4: location uniform in the bbox, window length
// uniform in [window_min_h, window_max_h] clipped to the episode, start uniform in [episode start,
// episode end - length].
std::vector<SensingTask> GenerateSensingTasks(const Config& config, const Projection& projection,
                                              Date date, uint64_t seed);

}  // namespace tsrl
