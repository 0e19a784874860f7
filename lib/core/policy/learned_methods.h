#pragma once
// The learned dispatchers, one entry each (docs/extending.md §2): the name `train-high --method`
// and the registry use, how tables print it, whether it is a baseline for Δ, its default speed
// controller, and how its torch-free policy is built from an exported folder. The libtorch side
// that trains each one is listed in learn/learners.h under the same name.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/infer/dispatch_policy.h"
#include "core/policy/model_card.h"

namespace tsrl {

class WeightFile;

using PolicyLoader =
    std::function<std::unique_ptr<DispatchPolicy>(const WeightFile&, const ModelCard&)>;

struct LearnedMethod {
  std::string name;      // train-high --method, the dispatcher's registered name: "tsrl", "deco"
  std::string label;     // as tables print it: "TSRL", "DECO"
  bool baseline = true;  // a baseline for Δ (TSRL and its ablations are not)
  std::string speed = "learned";  // eval's default speed controller (the paper: the baselines
                                  // fly the same frozen Stage I controller as TSRL)
  std::string doc;
  // How the original method learned, when our PPO replaces it (the README's method table).
  std::string original_rule;
  PolicyLoader load;
};

const std::vector<LearnedMethod>& LearnedMethods();
// By name, case-insensitively; UsageError listing the names when unknown.
const LearnedMethod& FindLearnedMethod(const std::string& name);

// The training methods `train-high --method` accepts: the learned methods plus "wo-sr" (TSRL's
// network trained without the shaping reward). Returns the learned method whose network it
// trains and, in *label, the method name its model.yaml records.
const LearnedMethod& TrainingMethod(const std::string& method, std::string* label);
std::vector<std::string> TrainingMethodNames();

// Loads dir/policy.bin with the architecture in dir/model.yaml.
std::unique_ptr<DispatchPolicy> LoadDispatchPolicy(const std::string& dir);

}  // namespace tsrl
