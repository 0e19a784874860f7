#pragma once
// The one place that decides what a fork of an episode sees after now (docs/methods.md §17).
//
//   sampled      what is fair: the orders released after now and the wind after now come from
//                `samples` days of the train split (never the episode's own day), the same days
//                for every candidate and every decision of the episode (common random numbers).
//                The wind is a forecast: what blows now, persisting and fading into the sampled
//                day's wind with time constant tau,
//                  w(t) = a w_now + (1 - a) w_day(t),   a = exp(-(t - now) / tau).
//                It reads the live episode only through SensingEnv::KnownSoFar.
//   clairvoyant  the episode's own day: the future exactly as it will be. An optimistic
//                reference, never a baseline.

#include <memory>
#include <vector>

#include "core/policy/lookahead.h"
#include "core/sim/scenario.h"

namespace tsrl {

class SensingEnv;

class Future {
 public:
  virtual ~Future() = default;
  // At an episode's start.
  virtual void Start(const SensingEnv& live) = 0;
  // The forks' days for the state `live` is in now, one per future; each begins with what is
  // known now (KnownSoFar) and is valid until the next Prepare.
  virtual void Prepare(const SensingEnv& live) = 0;
  virtual int count() const = 0;
  virtual const DayScenario& day(int k) const = 0;
};

// `source` (the city) is needed for kSampled only and must outlive the Future.
std::unique_ptr<Future> MakeFuture(const PlanSpec& spec, const ScenarioSource* source);

// The sampled future's days for an episode of (date, seed): `count` distinct train days, not
// `date` itself, in a fixed order drawn from (date, seed). Fewer when the split is smaller.
std::vector<Date> SampledFutureDays(const ScenarioSource& source, Date date, uint64_t seed,
                                    int count);

}  // namespace tsrl
