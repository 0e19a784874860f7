#include "core/sim/scenario.h"

#include <algorithm>
#include <cmath>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/log.h"
#include "core/util/rng.h"

namespace tsrl {

WindField::WindField(const WeatherSeries& series) {
  if (series.hours.empty()) return;
  first_ = series.hours.front().time_min;
  for (const auto& h : series.hours) hourly_.push_back({h.u_ms, h.v_ms});
}

Vec2 WindField::At(double abs_min) const {
  if (hourly_.empty()) return {};
  double pos = (abs_min - double(first_)) / 60.0;
  if (pos <= 0) return hourly_.front();
  size_t i = static_cast<size_t>(pos);
  if (i + 1 >= hourly_.size()) return hourly_.back();
  double w = pos - double(i);
  return hourly_[i] * (1 - w) + hourly_[i + 1] * w;
}

bool WindField::Covers(Date date) const {
  int64_t start = MinutesAtMidnight(date), end = start + 23 * 60;
  return !hourly_.empty() && start >= first_ && end <= first_ + 60 * int64_t(hourly_.size() - 1);
}

ScenarioSource::ScenarioSource(const Config& config, std::shared_ptr<const City> city,
                               std::shared_ptr<const WeatherSeries> weather)
    : config_(config), city_(std::move(city)), weather_(std::move(weather)), wind_(*weather_) {}

ScenarioSource ScenarioSource::FromCityFolder(const Config& config, const std::string& dir) {
  auto city = std::make_shared<City>(LoadCity(dir));
  auto weather = std::make_shared<WeatherSeries>(ReadWeatherCsv(JoinPath(dir, "weather.csv")));
  ScenarioSource source(config, city, weather);
  for (const auto& day : city->days)
    if (!source.wind_.Covers(day.date))
      throw UsageError(JoinPath(dir, "weather.csv") + " does not cover " + FormatIsoDate(day.date) +
                       "; rerun tsrl fetch-weather for the city's dates");
  log::Debug("read {}: {} hours of wind ({} filled)", JoinPath(dir, "weather.csv"),
             weather->hours.size(), weather->filled);
  return source;
}

std::vector<Date> ScenarioSource::Days(DaySplit split, int limit) const {
  std::vector<Date> days = city_->DaysOf(split);
  if (limit > 0 && static_cast<int>(days.size()) > limit) days.resize(limit);
  return days;
}

std::vector<SensingTask> GenerateSensingTasks(const Config& c, const Projection& projection,
                                              Date date, uint64_t seed) {
  Rng rng(DeriveSeed(seed, {HashString("sensing-tasks"), static_cast<uint64_t>(date.days)}));
  const double start = c.episode.start_min, end = c.episode.end_min;
  std::vector<SensingTask> tasks;
  for (int j = 0; j < c.sensing.count; ++j) {
    SensingTask t;
    t.id = j;
    t.lnglat = {rng.Uniform(c.city.bbox.lng_min, c.city.bbox.lng_max),
                rng.Uniform(c.city.bbox.lat_min, c.city.bbox.lat_max)};
    projection.ToXY(t.lnglat, &t.pos.x, &t.pos.y);
    double length =
        std::min(rng.Uniform(c.sensing.window_min_h, c.sensing.window_max_h) * 60, end - start);
    t.window_start = rng.Uniform(start, end - length);
    t.window_end = t.window_start + length;
    tasks.push_back(t);
  }
  return tasks;
}

DayScenario ScenarioSource::Make(Date date, uint64_t seed) const {
  DayScenario day;
  day.date = date;
  day.seed = seed;
  day.depot = city_->meta.depot;
  Projection projection(city_->meta.depot);
  for (const CityOrder* o : city_->OrdersOn(date)) {
    if (o->release_min > config_.episode.end_min) continue;  // not part of the episode
    day.orders.push_back({o, {o->x_m, o->y_m}, o->release_min, o->deadline_min});
  }
  std::stable_sort(day.orders.begin(), day.orders.end(), [](const SimOrder& a, const SimOrder& b) {
    return a.release_min < b.release_min;
  });
  day.tasks = GenerateSensingTasks(config_, projection, date, seed);
  const double dt = config_.sim.micro_step_min;
  const int steps =
      static_cast<int>(std::lround((config_.episode.end_min - config_.episode.start_min) / dt));
  const double midnight = double(MinutesAtMidnight(date));
  for (int s = 0; s < steps; ++s) {
    Vec2 w = wind_.At(midnight + config_.episode.start_min + s * dt);
    day.wind_ms.push_back(w);
    day.wind_mpm.push_back(w * 60.0);
  }
  return day;
}

}  // namespace tsrl
