#pragma once
// D2SN's network in libtorch (core/infer/d2sn_model.h has the architecture and the inference;
// the two are tested to agree), with a critic on the same pooled state as the HOLD head.

#include <memory>

#include "core/config/config.h"
#include "learn/dispatch_learner.h"

namespace tsrl {

std::unique_ptr<DispatchLearner> MakeD2snLearner(const Config& config);

}  // namespace tsrl
