#include "sim_fixture.h"

#include <cmath>

namespace tsrl::testing {

Config SimConfig(int uavs, int tasks, std::vector<std::string> sets) {
  sets.insert(sets.begin(),
              {"uav.count=" + std::to_string(uavs), "sensing.count=" + std::to_string(tasks)});
  return LoadConfig({}, sets);
}

ScenarioBuilder::ScenarioBuilder(const Config& config)
    : config_(config), projection_(config.city.bbox.Centre()) {
  day_.date = config.city.start_date;
  day_.depot = config.city.bbox.Centre();
  int steps = static_cast<int>(
      std::lround((config.episode.end_min - config.episode.start_min) / config.sim.micro_step_min));
  day_.wind_mpm.assign(steps, {0, 0});
  day_.wind_ms.assign(steps, {0, 0});
}

ScenarioBuilder& ScenarioBuilder::Order(double x, double y, double release, double deadline) {
  CityOrder& src = sources_.emplace_back();
  src.order_id = "o" + std::to_string(sources_.size() - 1);
  src.date = day_.date;
  src.release_min = release;
  src.deadline_min = deadline;
  src.x_m = x;
  src.y_m = y;
  src.stop = projection_.ToLngLat(x, y);
  day_.orders.push_back({&src, {x, y}, release, deadline});
  return *this;
}

ScenarioBuilder& ScenarioBuilder::Task(double x, double y, double ws, double we) {
  SensingTask t;
  t.id = static_cast<int>(day_.tasks.size());
  t.pos = {x, y};
  t.lnglat = projection_.ToLngLat(x, y);
  t.window_start = ws;
  t.window_end = we;
  day_.tasks.push_back(t);
  return *this;
}

ScenarioBuilder& ScenarioBuilder::Wind(Vec2 mpm) {
  for (size_t s = 0; s < day_.wind_mpm.size(); ++s) WindAtStep(static_cast<int>(s), mpm);
  return *this;
}

ScenarioBuilder& ScenarioBuilder::WindAtStep(int step, Vec2 mpm) {
  day_.wind_mpm[step] = mpm;
  day_.wind_ms[step] = mpm * (1.0 / 60);
  return *this;
}

const DayScenario& ScenarioBuilder::Build() { return day_; }

}  // namespace tsrl::testing
