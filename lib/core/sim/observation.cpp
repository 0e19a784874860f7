#include "core/sim/observation.h"

namespace tsrl {

void DispatchObservation::Resize(int uavs, int tasks) {
  num_uavs = uavs;
  num_tasks = tasks;
  uav.assign(size_t(uavs) * kUavFeatures, 0.f);
  task.assign(size_t(tasks) * kTaskFeatures, 0.f);
  global.assign(kGlobalFeatures, 0.f);
  uav_mask.assign(uavs, 0);
  task_mask.assign(tasks, 0);
  pair_mask.assign(size_t(uavs) * (tasks + 1), 0);
  added_distance_m.assign(size_t(uavs) * tasks, 0.f);
  distance_m.assign(size_t(uavs) * tasks, 0.f);
  carrying.assign(uavs, 0);
  insert_position.assign(size_t(uavs) * tasks, -1);
  state_version = 0;
  depot_insertions.assign(tasks, {});
  route_plan.Reserve(tasks + 2);  // the longest route: every task, a delivery, the depot
}

void SpeedObservation::Reserve(int max_rows) {
  uav.reserve(max_rows);
  features.reserve(size_t(max_rows) * kFeatures);
}

}  // namespace tsrl
