#include "core/policy/learned_speed.h"

#include "core/sim/observation.h"
#include "core/util/error.h"

namespace tsrl {

LearnedSpeedController::LearnedSpeedController(LowModel model) : model_(std::move(model)) {
  if (model_.info().features != SpeedObservation::kFeatures)
    throw UsageError("the velocity controller was trained on " +
                     std::to_string(model_.info().features) + " features; this tsrl observes " +
                     std::to_string(SpeedObservation::kFeatures));
}

void LearnedSpeedController::Act(const SpeedObservation& obs, std::span<double> fraction) {
  if (obs.rows == 0) return;
  scratch_.assign(obs.features.begin(),
                  obs.features.begin() + size_t(obs.rows) * SpeedObservation::kFeatures);
  const float* means = model_.Means(scratch_.data(), obs.rows);
  const LowModelInfo& info = model_.info();
  for (int r = 0; r < obs.rows; ++r) {
    double f = LowActionToFraction(means[r], info.min_speed_fraction);
    if (info.safety_cap)
      f = CapFraction(
          f, obs.features[size_t(r) * SpeedObservation::kFeatures + SpeedObservation::kMarginAtMax],
          info.plan_speed_fraction);
    fraction[r] = f;
  }
}

}  // namespace tsrl
