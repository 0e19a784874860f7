#pragma once
// DECO's networks in libtorch, for training (core/infer/deco_model.h has the architecture and
// the inference; the two are tested to agree): the selector and the scheduler over the shared
// trunk shape, and a critic on the mean UAV row, the mean active task row and the global row.

#include <memory>

#include "core/config/config.h"
#include "learn/dispatch_learner.h"

namespace tsrl {

std::unique_ptr<DispatchLearner> MakeDecoLearner(const Config& config);

}  // namespace tsrl
