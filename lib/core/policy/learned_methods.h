#pragma once
// The learned dispatchers, one descriptor each (docs/extending.md §4): everything the rest of
// tsrl knows about a learned method is here — the name `train-high --method` takes, how tables
// print it, whether it is a baseline for Δ, its default speed controller, its flags, the config
// it trains under and how its torch-free policy is built from an exported folder. The libtorch
// side (learn/learners.h) attaches each method's network by the descriptor's `network` name, and a
// test checks that both lists agree. The registry (core/policy/registry.h) makes each descriptor
// a method `eval`, `ablate` and `sweep` reach by name.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/infer/dispatch_policy.h"
#include "core/policy/model_card.h"

namespace tsrl {

class WeightFile;

using PolicyLoader =
    std::function<std::unique_ptr<DispatchPolicy>(const WeightFile&, const ModelCard&)>;

struct LearnedMethod {
  std::string name;   // train-high --method, model.yaml's variant: "tsrl", "wo-sr", "deco"
  std::string label;  // as tables print it, model.yaml's method: "TSRL", "w/o SR", "DECO"
  // The network it trains and flies (the dispatcher's registered name, model.yaml's
  // dispatcher): its own name, or another method's when it only trains differently (w/o SR
  // trains TSRL's network without the shaping reward).
  std::string network;
  bool baseline = true;           // a baseline for Δ (TSRL and its ablations are not)
  std::string speed = "learned";  // eval's default speed controller (the paper: the baselines
                                  // fly the same frozen Stage I controller as TSRL)
  // Permuting the UAV rows permutes its log-probabilities (false when a UAV's index is an
  // input, as DyPS's agent-id embedding); checked by the learner conformance test.
  bool uav_equivariant = true;
  // It keeps state of its own across macro steps (DispatchPolicy::Reset, SaveState).
  bool stateful = false;
  // It makes one decision per macro step (high.train.advantage = branch credits only such a
  // method: its branches start at the step's one decision).
  bool one_decision_per_step = false;
  // The config it trains under, "key=value" as --set takes them, applied after the user's
  // (train-high refuses a --set that contradicts them).
  std::vector<std::string> overrides;
  std::string doc;
  // How the original method learned, when our PPO replaces it (the README's method table).
  std::string original_rule;
  PolicyLoader load;
};

const std::vector<LearnedMethod>& LearnedMethods();
// By name or label, case-insensitively ("wo-sr", "WO-SR" and "w/o SR" are one method);
// UsageError listing the names when unknown.
const LearnedMethod& FindLearnedMethod(const std::string& name);
std::vector<std::string> LearnedMethodNames();

// The config `method` trains under: `config` with the method's overrides applied. Throws
// UsageError when `user_sets` (the --set values given) set one of them to another value.
Config MethodConfig(const LearnedMethod& method, const Config& config,
                    const std::vector<std::string>& user_sets);

// The card of a trained folder of `method` (model selection fills in the rest).
ModelCard CardFor(const LearnedMethod& method, const Config& config);

// Reads dir/model.yaml and checks it against the descriptors: its method, variant and
// dispatcher must name one learned method (a label edited to another method's is refused).
ModelCard ReadCheckedModelCard(const std::string& dir);
// Loads dir/policy.bin with the architecture in dir/model.yaml.
std::unique_ptr<DispatchPolicy> LoadDispatchPolicy(const std::string& dir);

}  // namespace tsrl
