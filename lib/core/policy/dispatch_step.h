#pragma once
// One macro step's dispatch: the ordered list of decisions a dispatcher makes at a decision
// epoch (docs/methods.md §1). Most dispatchers make one; methods that assign until they hold
// (D2SN) or decide per UAV (DECO's events) make several, each checked against the masks of the
// observation rebuilt after the previous one was applied.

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

}  // namespace tsrl
