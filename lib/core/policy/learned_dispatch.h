#pragma once
// Every learned network (core/policy/learned_methods.h) as a registered Dispatcher over its
// train-high folder, and the methods built on them: each learned method flown with its default
// speed controller, plus w/o VS (a TSRL folder flown at max speed). Greedy at evaluation unless
// `sample`.

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/infer/dispatch_policy.h"
#include "core/policy/registry.h"

namespace tsrl {

class LearnedDispatcher : public Dispatcher {
 public:
  LearnedDispatcher(std::unique_ptr<DispatchPolicy> policy, bool sample)
      : policy_(std::move(policy)), sample_(sample) {}
  void Reset(uint64_t episode_seed) override;
  MacroAction Decide(const DispatchObservation& obs) override;
  bool WantsAnother() const override { return policy_->WantsAnother(); }
  void SaveState(ByteWriter* out) const override {
    out->Put(rng_.state());
    policy_->SaveState(out);
  }
  void LoadState(ByteReader* in) override {
    rng_.set_state(in->Get<Rng::State>());
    policy_->LoadState(in);
  }

 private:
  std::unique_ptr<DispatchPolicy> policy_;
  bool sample_;
  Rng rng_;
};

void RegisterLearnedDispatchers(std::map<std::string, DispatcherFactory>* dispatchers,
                                std::vector<MethodSpec>* methods);

}  // namespace tsrl
