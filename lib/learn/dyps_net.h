#pragma once
// DyPS's network in libtorch (core/infer/dyps_model.h has the architecture and the inference;
// the two are tested to agree): K role-specific pointers, the role actor, the trajectory LSTM
// with its reward-prediction head, and a critic on [ubar ; zbar ; g].

#include <memory>

#include "core/config/config.h"
#include "learn/dispatch_learner.h"

namespace tsrl {

std::unique_ptr<DispatchLearner> MakeDypsLearner(const Config& config);

}  // namespace tsrl
