#pragma once
// One macro step's dispatch: the ordered list of decisions a dispatcher makes at a decision
// epoch (docs/methods.md §1). Most dispatchers make one; methods that assign until they hold
// (D2SN) or decide per UAV (DECO's events) make several, each checked against the masks of the
// observation rebuilt after the previous one was applied.

#include <vector>

#include "core/policy/policy.h"

namespace tsrl {

class SensingEnv;

// Builds the observation, asks `dispatcher`, applies its answer, and while it WantsAnother()
// rebuilds the observation after an assignment (a null decision changes nothing), sets
// obs->decision to the decisions so far and asks again, until it answers
// MacroAction::Stop(), no UAV is valid any more, or num_uavs + num_tasks decisions were made.
// Returns the number of decisions applied (0 when no UAV was valid). `decision_us`, if given,
// receives the time spent building observations and deciding (not applying).
int PlayDispatchStep(SensingEnv& env, Dispatcher& dispatcher, DispatchObservation* obs,
                     double* decision_us = nullptr);

// The rest of a macro step's list once `made` decisions were applied by someone else (a fork's
// base after a planner's first decision): rebuilds the observation, sets obs->decision = made
// and asks `dispatcher` as PlayDispatchStep does, under the same cap. Stop() is fine at once.
// Returns the decisions it applied.
int ContinueDispatchStep(SensingEnv& env, Dispatcher& dispatcher, DispatchObservation* obs,
                         int made);

// One micro step of `env` under `speed`: its airspeed for every UAV away from the depot, 0 for
// the others (landed UAVs ignore it). `obs`, `fractions` and `airspeeds` are the caller's
// scratch (fractions and airspeeds num_uavs long), so a step allocates nothing.
void FlyMicroStep(SensingEnv& env, SpeedController& speed, SpeedObservation* obs,
                  std::vector<double>* fractions, std::vector<double>* airspeeds);

}  // namespace tsrl
