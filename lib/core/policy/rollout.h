#pragma once
// Rollout (docs/methods.md §17): policy improvement by simulation over any dispatcher, the base
// (rollout.base, SFG by default). At each decision the base decides as it would; then its own
// choice, holding (the null action) and its best-ranked other pairs (rollout.candidates; 0 =
// every valid pair) are each tried on forks of the episode, the base playing on to the horizon
// under the episode's speed controller, and the candidate with the best mean J there is taken
// (ties go to the base's own choice, then to holding, then to the better-ranked pair). With
// the clairvoyant future and the day's end as horizon, its J is never below the base's: the
// base's own choice is always among the candidates and its fork is the base's own episode.
//
// It decides from its observation and the lookahead's answers only; the forks, and what future
// they see, are whoever runs the episode's (plan/fork_lookahead.h).

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/policy/registry.h"

namespace tsrl {

class RolloutDispatcher : public Dispatcher {
 public:
  // `base` is the dispatcher's registered name; `context` builds it (and the forks' copies).
  RolloutDispatcher(const std::string& base, const ComponentContext& context, PlanSpec spec,
                    int candidates);

  void Reset(uint64_t episode_seed) override;
  MacroAction Decide(const DispatchObservation& obs) override;
  bool WantsAnother() const override { return base_wants_another_; }
  void SaveState(ByteWriter* out) const override { base_->SaveState(out); }
  void LoadState(ByteReader* in) override { base_->LoadState(in); }
  const PlanSpec* plan_spec() const override { return &spec_; }
  void SetLookahead(Lookahead* lookahead) override { lookahead_ = lookahead; }

 private:
  // candidates_: the base's choice, holding, then the best-ranked other valid pairs.
  void ListCandidates(const DispatchObservation& obs, MacroAction base_choice);

  std::unique_ptr<Dispatcher> base_;
  PlanSpec spec_;
  int max_ranked_;  // 0 = every valid pair
  Lookahead* lookahead_ = nullptr;
  bool base_wants_another_ = false;
  std::vector<MacroAction> candidates_;
  std::vector<double> values_;
  std::vector<float> scores_;
  std::vector<int> ranked_;
  std::string base_state_;
};

// The planning spec of the config's rollout section (the base not yet bound).
PlanSpec RolloutPlanSpec(const Config& config, bool clairvoyant);

// Called once by the registry: the dispatchers `rollout` and `rollout-clairvoyant` and the
// methods Rollout and "Rollout (clairvoyant)".
void RegisterPlanners(std::map<std::string, DispatcherFactory>* dispatchers,
                      std::vector<MethodSpec>* methods);

// What eval appends to the label of a method whose forks see the episode's own future.
inline constexpr const char* kClairvoyantSuffix = " (clairvoyant)";

}  // namespace tsrl
