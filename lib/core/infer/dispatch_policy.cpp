#include "core/infer/dispatch_policy.h"

namespace tsrl {

ObservationNormalizers ObservationNormalizers::Load(const WeightFile& w) {
  return {LoadNormalizer(w, "norm_uav", DispatchObservation::kUavFeatures),
          LoadNormalizer(w, "norm_task", DispatchObservation::kTaskFeatures),
          LoadNormalizer(w, "norm_global", DispatchObservation::kGlobalFeatures)};
}

void ObservationNormalizers::Apply(const DispatchObservation& obs, NormalizedRows* out) const {
  out->uav.assign(obs.uav.begin(), obs.uav.end());
  uav.Normalize(out->uav.data(), obs.num_uavs);
  out->task.assign(obs.task.begin(), obs.task.end());
  task.Normalize(out->task.data(), obs.num_tasks);
  out->global.assign(obs.global.begin(), obs.global.end());
  global.Normalize(out->global.data(), 1);
}

}  // namespace tsrl
