#pragma once
// Basic simulator types. Units everywhere inside the simulator: metres, minutes, m/min, joules,
// J/min, cents.

#include <cmath>
#include <cstdint>

namespace tsrl {

struct Vec2 {
  double x = 0, y = 0;
  Vec2 operator+(Vec2 o) const { return {x + o.x, y + o.y}; }
  Vec2 operator-(Vec2 o) const { return {x - o.x, y - o.y}; }
  Vec2 operator*(double k) const { return {x * k, y * k}; }
  double Norm() const { return std::sqrt(x * x + y * y); }
};

inline double Distance(Vec2 a, Vec2 b) { return (a - b).Norm(); }

// SPEC 3.3.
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
// Statuses a sensing task may be given to (SPEC 3.6).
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

// The dispatcher's macro action: UAV `uav` takes task `task`; task = kNoTask is the null action.
struct MacroAction {
  static constexpr int kNoTask = -1;
  int uav = -1;
  int task = kNoTask;
};

}  // namespace tsrl
