#pragma once
// Observation buffers (SPEC 3.8): flat float arrays with masks, sized once per environment and
// reused every step, so building them allocates nothing.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace tsrl {

// What the dispatcher sees at a macro step.
struct DispatchObservation {
  // UAV row: x, y (relative to the depot, / region half-size), battery fraction, status one-hot
  // (6), carrying flag, distance to current target (/ half-size), direction to it (cos, sin),
  // slack to the carried order's deadline (/ 480 min, clipped to [-1, 1]), remaining route
  // length (/ half-size), queued sensing waypoints (/ 5), battery margin over the planned route
  // ((battery - reserve - route energy) / capacity).
  static constexpr int kUavFeatures = 17;
  // Task row: x, y (/ half-size), time to window start and to window end (/ episode length),
  // distance to depot (/ half-size), marginal coverage gain if completed now.
  static constexpr int kTaskFeatures = 6;
  // Global g_t: time of day (fraction of the episode), wind u, v (/ v_max), pending orders
  // (/ fleet), active tasks (/ task count), mean battery fraction, busy fraction,
  // phi so far / phi_max.
  static constexpr int kGlobalFeatures = 8;

  int num_uavs = 0, num_tasks = 0;
  double time_min = 0;
  std::vector<float> uav;          // num_uavs x kUavFeatures
  std::vector<float> task;         // num_tasks x kTaskFeatures
  std::vector<float> global;       // kGlobalFeatures
  std::vector<uint8_t> uav_mask;   // UAV has at least one valid task
  std::vector<uint8_t> task_mask;  // task is active (open, unassigned, not done)
  // num_uavs x (num_tasks + 1); column 0 is the null action (valid iff the UAV is).
  std::vector<uint8_t> pair_mask;
  // num_uavs x num_tasks: the cheapest insertion's added distance (m) for valid pairs.
  std::vector<float> added_distance_m;
  // num_uavs x num_tasks: straight-line distance from the UAV to the task (m).
  std::vector<float> distance_m;
  std::vector<uint8_t> carrying;  // per UAV
  bool any_valid = false;

  void Resize(int uavs, int tasks);
  bool PairValid(int i, int j) const { return pair_mask[i * (num_tasks + 1) + j + 1] != 0; }
};

// What the velocity controller sees, one row per UAV that is away from the depot.
struct SpeedObservation {
  // distance to the next waypoint (/ region half-size), the same in micro steps at v_max (clipped
  // to 4), along- and cross-track wind (/ v_max), battery fraction, margin over the return
  // requirement ((battery - reserve - direct return energy) / capacity), margin over the planned
  // route (likewise), has a deadline, slack to it (/ 480 min, clipped to [-1, 1]), leg type
  // one-hot (delivery, sensing, return), time of day (fraction of the episode), remaining route
  // length after the next waypoint (/ half-size), and two facts about the depot the SPEC's
  // list lacks but the value of a UAV's time depends on: pending orders (/ fleet) and the
  // fraction of the fleet idle at the depot; last, the margin if the rest of the route were
  // flown at v_max ((battery - reserve - that energy) / capacity), which the learned
  // controller's safety cap reads.
  static constexpr int kFeatures = 17;
  static constexpr int kMarginAtMax = 16;

  int rows = 0;
  std::vector<int> uav;         // the UAV of each row
  std::vector<float> features;  // rows x kFeatures
  void Reserve(int max_rows);
};

}  // namespace tsrl
