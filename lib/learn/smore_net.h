#pragma once
// SMORE's network in libtorch (core/infer/smore_model.h has the architecture and the inference;
// the two are tested to agree), with a critic on [c ; zbar ; g].

#include <memory>

#include "core/config/config.h"
#include "learn/dispatch_learner.h"

namespace tsrl {

std::unique_ptr<DispatchLearner> MakeSmoreLearner(const Config& config);

}  // namespace tsrl
