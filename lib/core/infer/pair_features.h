#pragma once
// What several learned dispatchers read from an observation besides its named columns: the
// cost of giving a task to a UAV, scaled as the networks take it, and a UAV's options in two
// numbers. The libtorch twins are in learn/dispatch_learner.h.

#include "core/sim/observation.h"

namespace tsrl {

// The scale of a pair's insertion cost as a network input: added distance / 10 km.
inline constexpr double kPairCostScaleM = 10000.0;

// The added distance of UAV i's cheapest insertion of task j, / kPairCostScaleM.
inline float PairCost(const DispatchObservation& obs, int i, int j) {
  return static_cast<float>(obs.added_distance_m[size_t(i) * obs.num_tasks + j] / kPairCostScaleM);
}

// A UAV's options: its cheapest insertion cost (/ 10 km, 1 when it may take no task) and the
// share of the tasks it may take.
void UavTaskSummary(const DispatchObservation& obs, int uav, float out[2]);

}  // namespace tsrl
