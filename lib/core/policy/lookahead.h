#pragma once
// What a planner may ask of the episode it plays (docs/methods.md §17): the value of first
// decisions, each tried on a fork of the episode as it is now. A planner never sees the
// simulator or the day: whatever runs the episode (eval's runner, the trainer) builds the forks
// and decides which future they play against (plan/future.h), so a planner labelled fair cannot
// read the episode's own future by accident or by design.

#include <functional>
#include <memory>
#include <span>
#include <string>

#include "core/sim/types.h"

namespace tsrl {

class Dispatcher;

// The future a fork plays against.
enum class FutureKind {
  kSampled,      // orders and wind after now from days of the train split: what is fair
  kClairvoyant,  // the episode's own: an optimistic reference, labelled "(clairvoyant)"
};
const char* FutureKindName(FutureKind kind);

// What a planner's lookahead plays on each fork, fixed for an episode.
struct PlanSpec {
  FutureKind future = FutureKind::kSampled;
  int samples = 1;                // futures per candidate (kSampled); common to every candidate
  double horizon_min = 0;         // how far a fork is played; 0 = to the day's end
  double forecast_tau_min = 120;  // the sampled wind's persistence time constant (future.h)
  // The dispatcher that plays on after the first decision (one per fork worker).
  std::function<std::unique_ptr<Dispatcher>()> make_base;
};

// One question: the first decision of each fork, and where the base takes over.
struct LookaheadQuery {
  std::span<const MacroAction> firsts;
  // The base's state (Dispatcher::SaveState) after it decided on the live observation: what it
  // plays on from, so that the fork of its own choice is exactly its own episode.
  const std::string* base_state = nullptr;
  // Whether the base goes on with this macro step's list after the first decision, and the
  // index (DispatchObservation::decision) of its next decision there.
  bool continue_step = false;
  int next_decision = 0;
};

class Lookahead {
 public:
  virtual ~Lookahead() = default;
  // value[c] = the mean over the futures of J at the horizon minus J now, with firsts[c]
  // applied now and the base playing on. The same for any thread count.
  virtual void Evaluate(const LookaheadQuery& query, std::span<double> value) = 0;
};

}  // namespace tsrl
