#pragma once
// Hand-built scenarios for simulator tests: orders, tasks and wind placed exactly.

#include <deque>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/sim/env.h"
#include "core/sim/scenario.h"

namespace tsrl::testing {

// Default test config: Hangzhou preset (v_max 500 m/min, battery 1000 kJ, k1 0.04, k2 4e-6),
// `uavs` UAVs, `tasks` sensing tasks, plus `sets`.
Config SimConfig(int uavs, int tasks, std::vector<std::string> sets = {});

class ScenarioBuilder {
 public:
  explicit ScenarioBuilder(const Config& config);
  // An order at planar (x, y) metres from the depot.
  ScenarioBuilder& Order(double x, double y, double release_min, double deadline_min);
  ScenarioBuilder& Task(double x, double y, double window_start, double window_end);
  // Constant wind (toward), m/min, for every step; or per step.
  ScenarioBuilder& Wind(Vec2 mpm);
  ScenarioBuilder& WindAtStep(int step, Vec2 mpm);
  const DayScenario& Build();

 private:
  Config config_;
  Projection projection_;
  std::deque<CityOrder> sources_;  // stable addresses
  DayScenario day_;
};

inline constexpr double kStart = 360;  // 06:00

}  // namespace tsrl::testing
