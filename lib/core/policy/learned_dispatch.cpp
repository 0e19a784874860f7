#include "core/policy/learned_dispatch.h"

#include <yaml-cpp/yaml.h>

#include "core/infer/weights.h"
#include "core/policy/model_store.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace tsrl {

void LearnedDispatcher::Reset(uint64_t episode_seed) {
  rng_.Seed(DeriveSeed(episode_seed, {HashString("learned-dispatcher")}));
}

MacroAction LearnedDispatcher::Decide(const DispatchObservation& obs) {
  return model_.Decide(obs, !sample_, &rng_);
}

DispatchModel LoadDispatchModel(const std::string& dir) {
  std::string yaml = JoinPath(dir, "model.yaml"), weights = JoinPath(dir, "policy.bin");
  if (!FileExists(yaml))
    throw UsageError("'" + dir + "' has no model.yaml; train a dispatcher with tsrl train-high");
  DispatchModelInfo info;
  try {
    YAML::Node n = YAML::LoadFile(yaml);
    std::string d = n["dispatcher"].as<std::string>();
    if (d != "tsrl" && d != "wo-sd")
      throw UsageError(yaml + ": dispatcher '" + d + "' is not tsrl or wo-sd");
    info.variant = d == "wo-sd" ? DispatchVariant::kSingleStage : DispatchVariant::kFactorised;
    info.embed = n["embed"].as<int>();
    info.hidden = n["hidden"].as<int>();
    info.head_hidden = n["head_hidden"].as<int>();
    info.heads = n["heads"].as<int>();
  } catch (const YAML::Exception& e) {
    throw UsageError(yaml + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!FileExists(weights)) throw UsageError("'" + weights + "' not found (train-high writes it)");
  return DispatchModel::FromWeights(WeightFile::Load(weights), info);
}

void RegisterLearnedDispatchers(std::map<std::string, DispatcherFactory>* dispatchers,
                                std::vector<MethodSpec>* methods) {
  auto factory = [](const ComponentContext& c) -> std::unique_ptr<Dispatcher> {
    if (c.model_dir.empty())
      throw UsageError("a learned dispatcher needs a train-high folder (eval --model DIR)");
    return std::make_unique<LearnedDispatcher>(
        c.models ? c.models->Dispatch(c.model_dir) : LoadDispatchModel(c.model_dir), c.sample);
  };
  (*dispatchers)["tsrl"] = factory;
  (*dispatchers)["wo-sd"] = factory;
  methods->push_back(
      {"TSRL", "tsrl", "learned", false, "factorised cross-attention dispatcher", {}});
  methods->push_back(
      {"w/o SD", "wo-sd", "learned", false, "ablation: single-stage dispatcher", {"wo-sd"}});
  methods->push_back(
      {"w/o VS", "tsrl", "max", false, "ablation: TSRL dispatcher at max speed", {"wo-vs"}});
  methods->push_back(
      {"w/o SR", "tsrl", "learned", false, "ablation: trained without shaping", {"wo-sr"}});
}

}  // namespace tsrl
