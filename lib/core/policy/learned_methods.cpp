#include "core/policy/learned_methods.h"

#include "core/infer/d2sn_model.h"
#include "core/infer/deco_model.h"
#include "core/infer/dispatch_model.h"
#include "core/infer/dyps_model.h"
#include "core/infer/smore_model.h"
#include "core/infer/weights.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

PolicyLoader TsrlLoader(DispatchVariant variant) {
  return [variant](const WeightFile& w, const ModelCard& card) -> std::unique_ptr<DispatchPolicy> {
    DispatchModelInfo info;
    info.variant = variant;
    info.embed = card.Architecture("embed");
    info.hidden = card.Architecture("hidden");
    info.head_hidden = card.Architecture("head_hidden");
    info.heads = card.Architecture("heads");
    return std::make_unique<DispatchModel>(DispatchModel::FromWeights(w, info));
  };
}

// For policies whose architecture is read from the weights themselves.
template <class Policy>
std::unique_ptr<DispatchPolicy> LoadPolicy(const WeightFile& w, const ModelCard&) {
  return std::make_unique<Policy>(Policy::FromWeights(w));
}

// For policies sized by model.yaml's embed, heads and layers.
template <class Policy, class Info>
std::unique_ptr<DispatchPolicy> LoadSized(const WeightFile& w, const ModelCard& card) {
  Info info;
  info.embed = card.Architecture("embed");
  info.heads = card.Architecture("heads");
  info.layers = card.Architecture("layers");
  return std::make_unique<Policy>(Policy::FromWeights(w, info));
}

}  // namespace

const std::vector<LearnedMethod>& LearnedMethods() {
  static const std::vector<LearnedMethod> methods = {
      {"tsrl", "TSRL", false, "learned", "factorised UAV-then-task cross-attention dispatcher",
       "PPO", TsrlLoader(DispatchVariant::kFactorised)},
      {"wo-sd", "w/o SD", false, "learned", "ablation: one softmax over all UAV x task pairs",
       "PPO", TsrlLoader(DispatchVariant::kSingleStage)},
      {"deco", "DECO", true, "learned",
       "hierarchical: per-UAV event selector (assign?) and task scheduler under the time mask",
       "one-step actor-critic with replay", LoadPolicy<DecoModel>},
      {"smore", "SMORE", true, "learned",
       "transformer encoders, UAV pointer then task pointer with the value/cost prior",
       "REINFORCE with a learned baseline", LoadSized<SmoreModel, SmoreInfo>},
      {"d2sn", "D2SN", true, "learned",
       "set encoders, cross-attention both ways, UAV x task pair scores + HOLD",
       "PPO over the inner assignment steps", LoadSized<D2snModel, D2snInfo>},
      {"dyps", "DyPS", true, "learned",
       "UAV agents with 3 role-specific pointers, roles re-drawn hourly from an LSTM behaviour "
       "embedding",
       "IPPO per role + PPO on the roles", LoadPolicy<DypsModel>},
  };
  return methods;
}

const LearnedMethod& FindLearnedMethod(const std::string& name) {
  const std::string key = ToLower(Trim(name));
  for (const auto& m : LearnedMethods())
    if (m.name == key || ToLower(m.label) == key) return m;
  std::vector<std::string> names;
  for (const auto& m : LearnedMethods()) names.push_back(m.name);
  throw UsageError("unknown learned dispatcher '" + name + "' (registered: " + Join(names, ", ") +
                   ")");
}

const LearnedMethod& TrainingMethod(const std::string& method, std::string* label) {
  if (ToLower(Trim(method)) == "wo-sr") {
    *label = "w/o SR";
    return FindLearnedMethod("tsrl");
  }
  try {
    const LearnedMethod& m = FindLearnedMethod(method);
    *label = m.label;
    return m;
  } catch (const UsageError&) {
    throw UsageError("--method must be one of " + Join(TrainingMethodNames(), ", ") + ", not '" +
                     method + "'");
  }
}

std::vector<std::string> TrainingMethodNames() {
  std::vector<std::string> names;
  for (const auto& m : LearnedMethods()) names.push_back(m.name);
  names.push_back("wo-sr");
  return names;
}

std::unique_ptr<DispatchPolicy> LoadDispatchPolicy(const std::string& dir) {
  ModelCard card = ReadModelCard(dir);
  const LearnedMethod& method = FindLearnedMethod(card.dispatcher);
  const std::string weights = JoinPath(dir, "policy.bin");
  if (!FileExists(weights)) throw UsageError("'" + weights + "' not found (train-high writes it)");
  return method.load(WeightFile::Load(weights), card);
}

}  // namespace tsrl
