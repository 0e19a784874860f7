#pragma once
// The learned dispatchers `tsrl` and `wo-sd` over a train-high folder, and the methods built on
// them: TSRL (tsrl + learned speed), w/o SD (wo-sd + learned), w/o VS (tsrl + max) and
// w/o SR (tsrl trained without shaping + learned). Greedy at evaluation unless `sample`.

#include <map>
#include <string>
#include <vector>

#include "core/infer/dispatch_model.h"
#include "core/policy/registry.h"

namespace tsrl {

class LearnedDispatcher : public Dispatcher {
 public:
  LearnedDispatcher(DispatchModel model, bool sample) : model_(std::move(model)), sample_(sample) {}
  void Reset(uint64_t episode_seed) override;
  MacroAction Decide(const DispatchObservation& obs) override;
  void SaveState(ByteWriter* out) const override { out->Put(rng_.state()); }
  void LoadState(ByteReader* in) override { rng_.set_state(in->Get<Rng::State>()); }

 private:
  DispatchModel model_;
  bool sample_;
  Rng rng_;
};

// Loads model_dir/policy.bin with the architecture in model_dir/model.yaml.
DispatchModel LoadDispatchModel(const std::string& model_dir);

void RegisterLearnedDispatchers(std::map<std::string, DispatcherFactory>* dispatchers,
                                std::vector<MethodSpec>* methods);

}  // namespace tsrl
