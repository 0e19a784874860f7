#pragma once
// Basic simulator types. Units everywhere inside the simulator: metres, minutes, m/min, joules,
// J/min, cents.

#include <cmath>
#include <cstdint>
#include <vector>

namespace tsrl {

struct Vec2 {
  double x = 0, y = 0;
  Vec2 operator+(Vec2 o) const { return {x + o.x, y + o.y}; }
  Vec2 operator-(Vec2 o) const { return {x - o.x, y - o.y}; }
  Vec2 operator*(double k) const { return {x * k, y * k}; }
  double Norm() const { return std::sqrt(x * x + y * y); }
};

inline double Distance(Vec2 a, Vec2 b) { return (a - b).Norm(); }

// docs/model.md §3.
enum class UavStatus : uint8_t {
  kIdle,              // at the depot, can take work
  kAssigned,          // flying a sensing-only route
  kDelivering,        // carrying an order
  kReturning,         // empty, heading to the depot
  kCharging,          // at the depot after a forced return, not yet ready
  kLowBatteryReturn,  // forced home
};
inline constexpr int kNumUavStatuses = 6;
const char* UavStatusName(UavStatus s);

inline bool IsLanded(UavStatus s) { return s == UavStatus::kIdle || s == UavStatus::kCharging; }
// Statuses a sensing task may be given to (docs/model.md §8.3).
inline bool CanTakeSensing(UavStatus s) {
  return s == UavStatus::kIdle || s == UavStatus::kAssigned || s == UavStatus::kDelivering ||
         s == UavStatus::kReturning;
}

enum class WaypointKind : uint8_t { kDelivery, kSensing, kDepot };

struct Waypoint {
  Vec2 pos;
  WaypointKind kind = WaypointKind::kDepot;
  int32_t id = -1;  // order index (delivery) or task index (sensing)
};

// What one UAV did during the last micro step.
struct UavStepStats {
  double airspeed_mpm = 0;     // commanded
  double groundspeed_mpm = 0;  // of the last leg flown
  double flight_min = 0;       // minutes away from the depot (flying or hovering)
  double energy_j = 0;
  double distance_m = 0;     // ground distance flown
  double coverage_gain = 0;  // increase of phi from the sensing it completed
  int delivered = 0, delivered_late = 0, sensed = 0, expired = 0;
  bool forced_return = false;
};

// The state of one UAV. Its route always ends at the depot; an idle UAV has an empty route.
struct UavState {
  Vec2 pos;
  double battery_j = 0;
  UavStatus status = UavStatus::kIdle;
  int carried = -1;  // order index, -1 when empty
  std::vector<Waypoint> route;
  double hover_left = 0;  // minutes of hovering left at route[0]
  bool charging = false;  // between charge_start and charge_end
  bool stranded = false;  // ran out of battery in flight
  UavStepStats step;
};

// The dispatcher's macro action: UAV `uav` takes task `task`; task = kNoTask is the null action.
struct MacroAction {
  static constexpr int kNoTask = -1;
  int uav = -1;
  int task = kNoTask;
  // "No further decision in this macro step": what a dispatcher that decides several times per
  // macro step returns once it is done (never as a step's first decision).
  static constexpr MacroAction Stop() { return {-1, kNoTask}; }
  constexpr bool is_stop() const { return uav < 0; }
};

}  // namespace tsrl
