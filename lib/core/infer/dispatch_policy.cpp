#include "core/infer/dispatch_policy.h"

namespace tsrl {

ObservationNormalizers ObservationNormalizers::Load(const WeightFile& w) {
  return {LoadNormalizer(w, "norm_uav", DispatchObservation::kUavFeatures),
          LoadNormalizer(w, "norm_task", DispatchObservation::kTaskFeatures),
          LoadNormalizer(w, "norm_global", DispatchObservation::kGlobalFeatures)};
}

}  // namespace tsrl
