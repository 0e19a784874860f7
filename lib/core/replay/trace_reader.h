#pragma once
// Reads the traces of `eval --trace DIR` (docs/formats.md §7) into what the replay page draws:
// per (date, seed) episode, step-major arrays of every UAV's state at the end of each micro step,
// and the sensing tasks, carried orders and deliveries that events.csv implies at those step
// ends (docs/replay.md §3).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/util/geo.h"

namespace tsrl {

// The integer units in which the page's data file holds these columns (docs/replay.md §3):
// value * scale, rounded.
inline constexpr double kWindScale = 100;    // m/s -> cm/s
inline constexpr double kBatteryScale = 10;  // kJ -> 0.1 kJ
inline constexpr double kSpeedScale = 1;     // m/min

// What a sensing task is at the end of a step; before its first event it is not shown.
enum class ReplayTaskState : uint8_t { kOpen, kAssigned, kDone, kExpired };
inline constexpr int kNumReplayTaskStates = 4;
const char* ReplayTaskStateName(ReplayTaskState state);

struct ReplayTask {
  struct Change {
    int step;  // from the end of this step on
    ReplayTaskState state;
    int uav;  // the UAV it is assigned to or was done by, -1 otherwise
  };
  int id = 0;
  int64_t lng_e6 = 0, lat_e6 = 0;  // micro-degrees
  std::vector<Change> changes;     // by step, at most one per step
};

struct ReplayDelivery {
  int step = 0;
  int64_t lng_e6 = 0, lat_e6 = 0;  // the order's stop
  int uav = -1;
  int order = -1;  // index into ReplayEpisode::orders
};

struct ReplayEpisode {
  std::string date;
  uint64_t seed = 0;
  int num_uavs = 0;
  std::vector<double> t_min;    // end of each micro step
  std::vector<double> wind_ms;  // u, v per step (toward east, north)
  // [step * num_uavs + uav]:
  std::vector<int64_t> lng_e6, lat_e6;
  std::vector<uint8_t> status;  // UavStatus
  std::vector<double> battery_kj, airspeed_mpm, groundspeed_mpm;
  std::vector<int> carried;                // index into `orders`, -1 when none
  std::vector<std::string> orders;         // order ids that appear in the episode's events
  std::vector<ReplayTask> tasks;           // by id
  std::vector<ReplayDelivery> deliveries;  // by step

  int num_steps() const { return static_cast<int>(t_min.size()); }
};

// One subfolder of a trace folder: a method at one fleet size.
struct ReplayTrace {
  std::string name;                     // the folder name, e.g. SFG_u20
  std::vector<ReplayEpisode> episodes;  // by date, then seed
  // Where the UAVs are at x_m = y_m = 0 (docs/formats.md §7.1), if any row has them there.
  std::optional<LngLat> depot;
  // Extent of every position in steps.csv and events.csv.
  double lng_min = 0, lng_max = 0, lat_min = 0, lat_max = 0;
};

// The names of DIR's trace subfolders (those holding steps.csv or events.csv), sorted by method
// and fleet size. Throws UsageError when DIR is missing, holds none, or a subfolder lacks one of
// the two files.
std::vector<std::string> FindTraceFolders(const std::string& dir);

// Reads DIR/steps.csv and DIR/events.csv, first checking them against DIR/trace.yaml
// (docs/formats.md §7.3; a folder without one is read with a warning).
// Throws UsageError naming the file, line and column of anything it cannot read, and naming the
// file that was cut short or edited.
ReplayTrace ReadTrace(const std::string& dir, const std::string& name);

}  // namespace tsrl
