#include "core/policy/dispatch_step.h"

#include <chrono>
#include <stdexcept>

#include "core/sim/env.h"

namespace tsrl {

int PlayDispatchStep(SensingEnv& env, Dispatcher& dispatcher, DispatchObservation* obs,
                     double* decision_us) {
  using Clock = std::chrono::steady_clock;
  double spent_us = 0;
  auto t0 = Clock::now();
  env.BuildDispatchObservation(obs);
  int decisions = 0;
  const int cap = obs->num_uavs + obs->num_tasks;
  while (obs->any_valid) {
    MacroAction action = dispatcher.Decide(*obs);
    spent_us += std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
    if (action.is_stop()) {
      if (decisions == 0)
        throw std::logic_error("a dispatcher answered Stop() to a macro step's first decision");
      break;
    }
    env.ApplyDispatch(action, obs);
    ++decisions;
    if (!dispatcher.WantsAnother() || decisions >= cap) break;
    t0 = Clock::now();
    // A null decision (or HOLD) leaves the simulator as it was: the observation still holds.
    if (action.task != MacroAction::kNoTask) env.BuildDispatchObservation(obs);
    obs->decision = decisions;
  }
  if (decision_us) *decision_us = spent_us;
  return decisions;
}

}  // namespace tsrl
