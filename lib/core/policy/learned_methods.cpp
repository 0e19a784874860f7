#include "core/policy/learned_methods.h"

#include "core/config/run_folder.h"
#include "core/infer/d2sn_model.h"
#include "core/infer/deco_model.h"
#include "core/infer/dyps_model.h"
#include "core/infer/smore_model.h"
#include "core/infer/tsrl_model.h"
#include "core/infer/weights.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/log.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

PolicyLoader TsrlLoader(TsrlVariant variant) {
  return [variant](const WeightFile& w, const ModelCard& card) -> std::unique_ptr<DispatchPolicy> {
    TsrlModelInfo info;
    info.variant = variant;
    info.embed = card.Architecture("embed");
    info.hidden = card.Architecture("hidden");
    info.head_hidden = card.Architecture("head_hidden");
    info.heads = card.Architecture("heads");
    return std::make_unique<TsrlModel>(TsrlModel::FromWeights(w, info));
  };
}

// For policies whose architecture is read from the weights themselves.
template <class Policy>
std::unique_ptr<DispatchPolicy> LoadPolicy(const WeightFile& w, const ModelCard&) {
  return std::make_unique<Policy>(Policy::FromWeights(w));
}

// DyPS reads its widths from the weights and its trajectory length from model.yaml.
std::unique_ptr<DispatchPolicy> LoadDyps(const WeightFile& w, const ModelCard& card) {
  const bool recorded = card.architecture.count("period_steps") > 0;
  return std::make_unique<DypsModel>(DypsModel::FromWeights(
      w, recorded ? card.Architecture("period_steps") : dyps::kUnrecordedPeriodSteps));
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

LearnedMethod Method(std::string name, std::string label, std::string doc,
                     std::string original_rule, PolicyLoader load) {
  LearnedMethod m;
  m.network = name;
  m.name = std::move(name);
  m.label = std::move(label);
  m.doc = std::move(doc);
  m.original_rule = std::move(original_rule);
  m.load = std::move(load);
  return m;
}

// TSRL and its ablations: not baselines for Δ.
LearnedMethod Ours(LearnedMethod m) {
  m.baseline = false;
  m.one_decision_per_step = true;
  return m;
}

std::vector<LearnedMethod> Descriptors() {
  LearnedMethod tsrl =
      Ours(Method("tsrl", "TSRL", "factorised UAV-then-task cross-attention dispatcher", "PPO",
                  TsrlLoader(TsrlVariant::kFactorised)));
  LearnedMethod wo_sd =
      Ours(Method("wo-sd", "w/o SD", "ablation: one softmax over all UAV x task pairs", "PPO",
                  TsrlLoader(TsrlVariant::kSingleStage)));
  LearnedMethod wo_sr = Ours(Method(
      "wo-sr", "w/o SR", "ablation: TSRL trained without the shaping reward", "PPO", tsrl.load));
  wo_sr.network = tsrl.network;
  wo_sr.overrides = {"reward.lambda_shape=0"};
  LearnedMethod dyps = Method(
      "dyps", "DyPS",
      "UAV agents with 3 role-specific pointers, roles re-drawn hourly from an LSTM behaviour "
      "embedding",
      "IPPO per role + PPO on the roles", LoadDyps);
  dyps.uav_equivariant = false;  // its agent-id embedding reads a UAV's index
  dyps.stateful = true;          // roles and trajectories
  return {
      tsrl,
      wo_sd,
      wo_sr,
      Method("deco", "DECO",
             "hierarchical: per-UAV event selector (assign?) and task scheduler under the time "
             "mask",
             "one-step actor-critic with replay", LoadPolicy<DecoModel>),
      Method("smore", "SMORE",
             "transformer encoders, UAV pointer then task pointer with the value/cost prior",
             "REINFORCE with a learned baseline", LoadSized<SmoreModel, SmoreInfo>),
      Method("d2sn", "D2SN",
             "set encoders, cross-attention both ways, UAV x task pair scores + HOLD",
             "PPO over the inner assignment steps", LoadSized<D2snModel, D2snInfo>),
      dyps,
  };
}

}  // namespace

const std::vector<LearnedMethod>& LearnedMethods() {
  static const std::vector<LearnedMethod> methods = Descriptors();
  return methods;
}

const LearnedMethod& FindLearnedMethod(const std::string& name) {
  const std::string key = NameKey(name);
  for (const auto& m : LearnedMethods())
    if (NameKey(m.name) == key || NameKey(m.label) == key) return m;
  throw UsageError("unknown learned method '" + name + "' (one of " +
                   Join(LearnedMethodNames(), ", ") + ")");
}

std::vector<std::string> LearnedMethodNames() {
  std::vector<std::string> names;
  for (const auto& m : LearnedMethods()) names.push_back(m.name);
  return names;
}

Config MethodConfig(const LearnedMethod& method, const Config& config,
                    const std::vector<std::string>& user_sets) {
  const Config forced = ApplySets(config, method.overrides);
  for (const std::string& override : method.overrides) {
    const std::string key(Trim(override.substr(0, override.find('='))));
    for (const std::string& set : user_sets)
      if (Trim(set.substr(0, set.find('='))) == key &&
          ConfigValueText(config, key) != ConfigValueText(forced, key))
        throw UsageError("--set " + set + " contradicts --method " + method.name +
                         ", which trains with " + override);
  }
  return forced;
}

ModelCard CardFor(const LearnedMethod& method, const Config& config) {
  ModelCard card;
  card.method = method.label;
  card.dispatcher = method.network;
  card.speed = method.speed;
  card.baseline = method.baseline;
  card.variant = method.name;
  card.trained_uavs = config.uav.count;
  card.city = config.city.name;
  return card;
}

ModelCard ReadCheckedModelCard(const std::string& dir) {
  ModelCard card = ReadModelCard(dir);
  const LearnedMethod* method = nullptr;
  try {
    method = &FindLearnedMethod(card.variant);
  } catch (const UsageError& e) {
    throw UsageError(card.path + ": variant: " + e.what());
  }
  if (method->network != card.dispatcher || method->label != card.method)
    throw UsageError(card.path + " is inconsistent: method '" + card.method + "', dispatcher '" +
                     card.dispatcher + "', variant '" + card.variant + "', but a " + method->name +
                     " folder has method '" + method->label + "' and dispatcher '" +
                     method->network + "' (was model.yaml edited?)");
  // The run that wrote the folder records its method in the manifest too: a card relabelled
  // to a method with the same weight layout (TSRL as w/o SD) is caught there.
  const std::string trained = ManifestValue(dir, "", "method");
  if (!trained.empty() && NameKey(trained) != NameKey(method->name))
    throw UsageError(card.path + " says " + method->label + ", but " +
                     JoinPath(dir, "manifest.yaml") + " says the folder was made as '" + trained +
                     "' (was model.yaml edited?)");
  // How a method is tabulated and flown is the descriptor's, not the card's to change.
  if (card.baseline != method->baseline || card.speed != method->speed) {
    log::Warn("{}: baseline/speed differ from {}'s ({}, {}); the method's are used", card.path,
              method->label, method->baseline ? "a baseline" : "not a baseline", method->speed);
    card.baseline = method->baseline;
    card.speed = method->speed;
  }
  return card;
}

std::unique_ptr<DispatchPolicy> LoadDispatchPolicy(const std::string& dir) {
  ModelCard card = ReadCheckedModelCard(dir);
  const std::string weights = JoinPath(dir, "policy.bin");
  if (!FileExists(weights)) throw UsageError("'" + weights + "' not found (train-high writes it)");
  try {
    return FindLearnedMethod(card.variant).load(WeightFile::Load(weights), card);
  } catch (const UsageError& e) {
    throw UsageError(weights + " does not hold a " + card.method + " network: " + e.what());
  }
}

}  // namespace tsrl
