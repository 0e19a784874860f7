#pragma once
// The libtorch side of every learned method (core/policy/learned_methods.h): the network the
// Stage II trainer trains, attached by the descriptor's `network` name. A test checks that every
// descriptor has its network here and every network here a descriptor.

#include <functional>
#include <map>
#include <memory>
#include <string>

#include "core/config/config.h"
#include "core/policy/learned_methods.h"
#include "learn/dispatch_learner.h"

namespace tsrl {

class RunningMeanStd;

using LearnerFactory = std::function<std::unique_ptr<DispatchLearner>(const Config&)>;

// By network name ("tsrl", "wo-sd", "deco", ...).
const std::map<std::string, LearnerFactory>& LearnerFactories();

// The network of `method`, widths from `config`; its initial weights come from torch's
// process-global generator (seed it first: SeedNetworkInit in learn/ppo_run.h).
std::unique_ptr<DispatchLearner> MakeLearner(const LearnedMethod& method, const Config& config);

// Writes `learner` as a model folder `eval` reads: policy.bin (its weights and the three
// observation normalisers) and model.yaml (`card` with the learner's architecture).
void ExportModelFolder(DispatchLearner& learner, const RunningMeanStd& norm_uav,
                       const RunningMeanStd& norm_task, const RunningMeanStd& norm_global,
                       ModelCard card, const std::string& dir);

}  // namespace tsrl
