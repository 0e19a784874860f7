#pragma once
// Named observation columns (docs/model.md §13).
//
// Every network reads these columns by name: `row[uav_col::kBattery]`, never `row[2]`. The
// tables in feature_columns.cpp give each column's name, scale and meaning; `tsrl features`
// prints them, and docs/model.md §13 shows the same tables (a test keeps the two in step).

#include <span>
#include <string>

namespace tsrl {

// Dispatcher: one row per UAV (docs/model.md §13.1).
namespace uav_col {
enum : int {
  kPosX,
  kPosY,
  kBattery,
  kStatusIdle,
  kStatusAssigned,
  kStatusDelivering,
  kStatusReturning,
  kStatusCharging,
  kStatusLowBatteryReturn,
  kCarrying,
  kTargetDist,
  kTargetDirX,
  kTargetDirY,
  kDeadlineSlack,
  kRouteLength,
  kSensingQueued,
  kRouteMargin,
  kCount
};
}  // namespace uav_col

// Dispatcher: one row per sensing task (§13.2).
namespace task_col {
enum : int { kPosX, kPosY, kOpensIn, kClosesIn, kDepotDist, kCoverageGain, kCount };
}  // namespace task_col

// Dispatcher: the global vector g_t (§13.3).
namespace global_col {
enum : int {
  kDayProgress,
  kWindU,
  kWindV,
  kPendingOrders,
  kActiveTasks,
  kMeanBattery,
  kBusyFraction,
  kCoverageProgress,
  kCount
};
}  // namespace global_col

// Velocity controller: one row per UAV away from the depot (§13.4).
namespace speed_col {
enum : int {
  kWaypointDist,
  kWaypointSteps,
  kWindAlong,
  kWindCross,
  kBattery,
  kReturnMargin,
  kRouteMargin,
  kCarrying,
  kDeadlineSlack,
  kLegDelivery,
  kLegSensing,
  kLegReturn,
  kDayProgress,
  kRestRouteLength,
  kPendingOrders,
  kIdleFraction,
  kMarginAtMax,
  kCount
};
}  // namespace speed_col

struct FeatureColumn {
  const char* name;     // snake_case, stable: networks and docs use it
  const char* scale;    // how the value is normalised
  const char* meaning;  // what it says
};

// One table per row kind, in column order.
std::span<const FeatureColumn> UavColumns();
std::span<const FeatureColumn> TaskColumns();
std::span<const FeatureColumn> GlobalColumns();
std::span<const FeatureColumn> SpeedColumns();

// One table as Markdown (`| # | name | scale | meaning |`), as docs/model.md §13 shows it.
std::string FeatureTableMarkdown(std::span<const FeatureColumn> columns);
// The four, headed as in docs/model.md §13.
std::string FeatureTablesMarkdown();

}  // namespace tsrl
