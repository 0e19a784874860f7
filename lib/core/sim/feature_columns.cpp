#include "core/sim/feature_columns.h"

#include <array>

namespace tsrl {

namespace {

constexpr std::array<FeatureColumn, uav_col::kCount> kUavColumns = {{
    {"pos_x", "x / H", "UAV position, east of the depot"},
    {"pos_y", "y / H", "UAV position, north of the depot"},
    {"battery", "e / C", "battery fraction"},
    {"status_idle", "0/1", "status is `IDLE`"},
    {"status_assigned", "0/1", "status is `ASSIGNED`"},
    {"status_delivering", "0/1", "status is `DELIVERING`"},
    {"status_returning", "0/1", "status is `RETURNING`"},
    {"status_charging", "0/1", "status is `CHARGING`"},
    {"status_low_battery_return", "0/1", "status is `LOW_BATTERY_RETURN` (also stranded UAVs)"},
    {"carrying", "0/1", "the UAV carries an order"},
    {"target_dist", "distance / H",
     "straight-line distance to the first waypoint of its route; 0 when landed"},
    {"target_dir_x", "unit vector",
     "east component of the direction to that waypoint; 0 when landed or on it"},
    {"target_dir_y", "unit vector", "north component of the same direction"},
    {"deadline_slack", "(l_c − t) / 480 min, clipped to [−1, 1]",
     "time left to the carried order's deadline (negative when late); 0 when not carrying"},
    {"route_length", "length / H",
     "length of the remaining route from the UAV's position through every waypoint to the depot; 0 "
     "when landed"},
    {"sensing_queued", "count / 5 (not clipped)", "sensing waypoints in its route"},
    {"route_margin", "(e − R − E_route) / C, clipped to [−1, 1]",
     "battery left above the reserve after the rest of the route at its plan (§9, hovers "
     "included); (e − R)/C when landed"},
}};

constexpr std::array<FeatureColumn, task_col::kCount> kTaskColumns = {{
    {"pos_x", "x / H", "task location, east of the depot"},
    {"pos_y", "y / H", "task location, north of the depot"},
    {"opens_in", "(tw_s − t) / T_ep", "time until the window opens (negative once open)"},
    {"closes_in", "(tw_e − t) / T_ep", "time until the window closes (negative once closed)"},
    {"depot_dist", "distance / H", "straight-line distance from the depot"},
    {"coverage_gain", "φ units (unscaled)",
     "φ(Z ∪ {sample}) − φ(Z) for a sample at the task's location in the current time slot; 0 for a "
     "task already done"},
}};

constexpr std::array<FeatureColumn, global_col::kCount> kGlobalColumns = {{
    {"day_progress", "(t − episode start) / T_ep", "time of day as a fraction of the episode"},
    {"wind_u", "u / v_max (both m/min)", "wind toward the east"},
    {"wind_v", "v / v_max", "wind toward the north"},
    {"pending_orders", "count / N", "orders released and waiting in the queue, per UAV"},
    {"active_tasks", "count / M", "active sensing tasks (§8.1), as a fraction of all tasks"},
    {"mean_battery", "mean of e / C", "fleet mean battery fraction"},
    {"busy_fraction", "count / N",
     "share of UAVs not landed (not `IDLE` or `CHARGING`; stranded UAVs count as busy)"},
    {"coverage_progress", "φ / φ_max(M)", "coverage so far relative to its maximum (§10.4)"},
}};

constexpr std::array<FeatureColumn, speed_col::kCount> kSpeedColumns = {{
    {"waypoint_dist", "distance / H", "straight-line distance to the next waypoint"},
    {"waypoint_steps", "distance / (v_max·Δt), clipped to [0, 4]",
     "the same in micro steps at v_max in still air"},
    {"wind_along", "w_a / v_max",
     "wind component along the track to the next waypoint (positive = tailwind)"},
    {"wind_cross", "w_c / v_max",
     "wind component across that track (positive = toward the left of the track)"},
    {"battery", "e / C", "battery fraction"},
    {"return_margin", "(e − R − E_home) / C, clipped to [−1, 1]",
     "battery left above the reserve after flying straight home at the planning airspeed (§9; −1 "
     "when the wind blocks the way)"},
    {"route_margin", "(e − R − E_route) / C, clipped to [−1, 1]",
     "battery left above the reserve after the rest of the route at its plan (§9.4); unlike §13.1 "
     "#16, hovers are not included"},
    {"carrying", "0/1", "the UAV carries an order (so it has a deadline)"},
    {"deadline_slack", "(l_c − t) / 480 min, clipped to [−1, 1]",
     "time left to the carried order's deadline; 0 when not carrying"},
    {"leg_delivery", "0/1", "the next waypoint is a delivery destination"},
    {"leg_sensing", "0/1", "the next waypoint is a sensing task"},
    {"leg_return", "0/1", "the next waypoint is the depot"},
    {"day_progress", "(t − episode start) / T_ep", "time of day as a fraction of the episode"},
    {"rest_route_length", "length / H",
     "route length after the next waypoint, through the remaining waypoints to the depot"},
    {"pending_orders", "count / N",
     "orders waiting in the queue, per UAV (the same for every row)"},
    {"idle_fraction", "count / N", "share of UAVs `IDLE` at the depot (the same for every row)"},
    {"margin_at_max", "(e − R − E_vmax) / C, clipped to [−1, 1]",
     "battery left above the reserve if the rest of the route were flown at v_max (legs only, no "
     "hovers; −1 when the wind blocks a leg); read by the safety cap ([methods "
     "§11](methods.md#11-speed-controller-learned))"},
}};

std::string Table(const char* heading, std::span<const FeatureColumn> columns) {
  return std::string(heading) + "\n\n" + FeatureTableMarkdown(columns);
}

}  // namespace

std::string FeatureTableMarkdown(std::span<const FeatureColumn> columns) {
  std::string out = "| # | name | scale | meaning |\n|---|---|---|---|\n";
  for (size_t i = 0; i < columns.size(); ++i)
    out += "| " + std::to_string(i) + " | `" + columns[i].name + "` | " + columns[i].scale + " | " +
           columns[i].meaning + " |\n";
  return out;
}

std::span<const FeatureColumn> UavColumns() { return kUavColumns; }
std::span<const FeatureColumn> TaskColumns() { return kTaskColumns; }
std::span<const FeatureColumn> GlobalColumns() { return kGlobalColumns; }
std::span<const FeatureColumn> SpeedColumns() { return kSpeedColumns; }

std::string FeatureTablesMarkdown() {
  return Table("### 13.1 Dispatcher: UAV row", kUavColumns) + "\n" +
         Table("### 13.2 Dispatcher: task row", kTaskColumns) + "\n" +
         Table("### 13.3 Dispatcher: global vector", kGlobalColumns) + "\n" +
         Table("### 13.4 Velocity controller row", kSpeedColumns);
}

}  // namespace tsrl
