#include "core/policy/rollout.h"

#include <algorithm>
#include <stdexcept>

#include "core/policy/heuristics.h"
#include "core/util/error.h"

namespace tsrl {

RolloutDispatcher::RolloutDispatcher(const std::string& base, const ComponentContext& context,
                                     PlanSpec spec, int candidates)
    : base_(MakeDispatcher(base, context)), spec_(std::move(spec)), max_ranked_(candidates) {
  if (base_->plan_spec())
    throw UsageError("rollout.base names a planner: a rollout plays on with a plain dispatcher");
  spec_.make_base = [base, context] { return MakeDispatcher(base, context); };
}

void RolloutDispatcher::Reset(uint64_t episode_seed) {
  base_->Reset(episode_seed);
  base_wants_another_ = false;
}

void RolloutDispatcher::ListCandidates(const DispatchObservation& obs, MacroAction base_choice) {
  candidates_.assign(1, base_choice);
  if (base_choice.task != MacroAction::kNoTask) candidates_.push_back(NullActionFor(obs));
  const int n = obs.num_uavs, m = obs.num_tasks;
  // The base's own ranking, else SFG's (the least added distance first).
  scores_.resize(size_t(n) * m);
  if (!base_->RankPairs(obs, &scores_))
    for (size_t k = 0; k < scores_.size(); ++k) scores_[k] = -obs.added_distance_m[k];
  ranked_.clear();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j)
      if (obs.PairValid(i, j) && !(i == base_choice.uav && j == base_choice.task))
        ranked_.push_back(i * m + j);
  const size_t keep =
      max_ranked_ > 0 ? std::min<size_t>(max_ranked_, ranked_.size()) : ranked_.size();
  // Higher score first; a tie goes to the lower (UAV, task) index, so the list is deterministic.
  std::partial_sort(ranked_.begin(), ranked_.begin() + keep, ranked_.end(), [&](int a, int b) {
    return scores_[a] != scores_[b] ? scores_[a] > scores_[b] : a < b;
  });
  for (size_t k = 0; k < keep; ++k) candidates_.push_back({ranked_[k] / m, ranked_[k] % m});
}

MacroAction RolloutDispatcher::Decide(const DispatchObservation& obs) {
  if (!lookahead_)
    throw std::logic_error("a Rollout dispatcher was asked to decide without a lookahead");
  const MacroAction base_choice = base_->Decide(obs);
  if (base_choice.is_stop()) return base_choice;  // the base ends this macro step's list
  base_wants_another_ = base_->WantsAnother();
  ListCandidates(obs, base_choice);
  if (candidates_.size() == 1) return base_choice;
  ByteWriter state;
  base_->SaveState(&state);
  base_state_ = state.bytes();
  values_.resize(candidates_.size());
  LookaheadQuery query;
  query.firsts = candidates_;
  query.base_state = &base_state_;
  query.continue_step = base_wants_another_;
  query.next_decision = obs.decision + 1;
  lookahead_->Evaluate(query, values_);
  size_t best = 0;
  for (size_t c = 1; c < candidates_.size(); ++c)
    if (values_[c] > values_[best]) best = c;
  return candidates_[best];
}

PlanSpec RolloutPlanSpec(const Config& config, bool clairvoyant) {
  const RolloutConfig& r = config.rollout;
  PlanSpec spec;
  spec.future = clairvoyant || r.future == RolloutFuture::kClairvoyant ? FutureKind::kClairvoyant
                                                                       : FutureKind::kSampled;
  spec.samples = spec.future == FutureKind::kClairvoyant ? 1 : r.samples;
  spec.horizon_min = r.horizon_min;
  spec.forecast_tau_min = r.forecast_tau_min;
  return spec;
}

void RegisterPlanners(std::map<std::string, DispatcherFactory>* dispatchers,
                      std::vector<MethodSpec>* methods) {
  auto factory = [](bool clairvoyant) {
    return [clairvoyant](const ComponentContext& c) -> std::unique_ptr<Dispatcher> {
      const MethodSpec& base = FindMethod(c.config->rollout.base);
      return std::make_unique<RolloutDispatcher>(base.dispatcher, c,
                                                 RolloutPlanSpec(*c.config, clairvoyant),
                                                 c.config->rollout.candidates);
    };
  };
  (*dispatchers)["rollout"] = factory(false);
  (*dispatchers)["rollout-clairvoyant"] = factory(true);
  methods->push_back({"Rollout",
                      "rollout",
                      "max",
                      false,
                      "planner: the base's best candidates tried on forks of the episode, "
                      "sampled futures",
                      {},
                      "",
                      ""});
  methods->push_back({std::string("Rollout") + kClairvoyantSuffix,
                      "rollout-clairvoyant",
                      "max",
                      false,
                      "Rollout with the episode's own future: a reference, not a method",
                      {"Rollout-clairvoyant"},
                      "",
                      ""});
}

}  // namespace tsrl
