#pragma once
// Observation buffers (docs/model.md §13): flat float arrays with masks, sized once per environment
// and reused every step, so building them allocates nothing.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/sim/feature_columns.h"
#include "core/sim/route_plan.h"

namespace tsrl {

// What the dispatcher sees at a macro step.
struct DispatchObservation {
  // Row widths; the columns are named in features.h (uav_col, task_col, global_col) and listed
  // in docs/model.md §13.
  static constexpr int kUavFeatures = uav_col::kCount;
  static constexpr int kTaskFeatures = task_col::kCount;
  static constexpr int kGlobalFeatures = global_col::kCount;

  int num_uavs = 0, num_tasks = 0;
  double time_min = 0;
  // Which decision of the macro step this observation is for: 0 for the first, k after k
  // assignments were applied (PlayDispatchStep sets it).
  int decision = 0;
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

  // The planner's work behind the masks, which ApplyDispatch reuses: the cheapest insertion
  // position of every valid pair (num_uavs x num_tasks, -1 = invalid). It describes the
  // simulator state named by `state_version` and no other.
  std::vector<int> insert_position;
  uint64_t state_version = 0;
  // The planner's scratch while the observation is built (one UAV's route at a time).
  RoutePlan route_plan;
  std::vector<DepotInsertion> depot_insertions;

  void Resize(int uavs, int tasks);
  bool PairValid(int i, int j) const { return pair_mask[i * (num_tasks + 1) + j + 1] != 0; }
};

// What the velocity controller sees, one row per UAV that is away from the depot.
struct SpeedObservation {
  // Row width; the columns are named in features.h (speed_col) and listed in docs/model.md §13.
  static constexpr int kFeatures = speed_col::kCount;
  static constexpr int kMarginAtMax = speed_col::kMarginAtMax;

  int rows = 0;
  std::vector<int> uav;         // the UAV of each row
  std::vector<float> features;  // rows x kFeatures
  void Reserve(int max_rows);
};

}  // namespace tsrl
