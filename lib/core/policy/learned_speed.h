#pragma once
// The `learned` speed controller: the Stage I velocity controller over exported weights,
// deterministic (the Gaussian's mean) at evaluation. It plans feasibility at the planning
// fraction it was trained with.

#include <vector>

#include "core/infer/low_model.h"
#include "core/policy/policy.h"

namespace tsrl {

class LearnedSpeedController : public SpeedController {
 public:
  explicit LearnedSpeedController(LowModel model);
  double planning_fraction() const override { return model_.info().plan_speed_fraction; }
  void Act(const SpeedObservation& obs, std::span<double> fraction) override;

 private:
  LowModel model_;
  std::vector<float> scratch_;
};

}  // namespace tsrl
