#include "core/policy/learned_dispatch.h"

#include "core/policy/learned_methods.h"
#include "core/policy/model_store.h"
#include "core/util/error.h"

namespace tsrl {

void LearnedDispatcher::Reset(uint64_t episode_seed) {
  rng_.Seed(DeriveSeed(episode_seed, {HashString("learned-dispatcher")}));
  policy_->Reset(episode_seed);
}

MacroAction LearnedDispatcher::Decide(const DispatchObservation& obs) {
  return policy_->Decide(obs, !sample_, &rng_);
}

void RegisterLearnedDispatchers(std::map<std::string, DispatcherFactory>* dispatchers,
                                std::vector<MethodSpec>* methods) {
  auto factory = [](const ComponentContext& c) -> std::unique_ptr<Dispatcher> {
    if (c.model_dir.empty())
      throw UsageError("a learned dispatcher needs a train-high folder (eval --model DIR)");
    return std::make_unique<LearnedDispatcher>(
        c.models ? c.models->Dispatch(c.model_dir) : LoadDispatchPolicy(c.model_dir), c.sample);
  };
  for (const LearnedMethod& m : LearnedMethods()) {
    if (m.network == m.name) (*dispatchers)[m.network] = factory;
    methods->push_back({m.label, m.network, m.speed, m.baseline, m.doc, {m.name}, m.label, m.name});
  }
  // TSRL's dispatcher without the learned controller: an eval-time ablation of a TSRL folder.
  const LearnedMethod& tsrl = FindLearnedMethod("tsrl");
  methods->push_back({"w/o VS",
                      tsrl.network,
                      "max",
                      false,
                      "ablation: TSRL dispatcher at max speed",
                      {"wo-vs"},
                      tsrl.label,
                      tsrl.name});
}

}  // namespace tsrl
