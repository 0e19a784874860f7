#include "core/policy/dispatch_step.h"

#include <algorithm>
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

int ContinueDispatchStep(SensingEnv& env, Dispatcher& dispatcher, DispatchObservation* obs,
                         int made) {
  env.BuildDispatchObservation(obs);
  obs->decision = made;
  const int cap = obs->num_uavs + obs->num_tasks;
  int applied = 0;
  while (obs->any_valid && made < cap) {
    const MacroAction action = dispatcher.Decide(*obs);
    if (action.is_stop()) break;
    env.ApplyDispatch(action, obs);
    ++made;
    ++applied;
    if (!dispatcher.WantsAnother()) break;
    if (action.task != MacroAction::kNoTask) env.BuildDispatchObservation(obs);
    obs->decision = made;
  }
  return applied;
}

void FlyMicroStep(SensingEnv& env, SpeedController& speed, SpeedObservation* obs,
                  std::vector<double>* fractions, std::vector<double>* airspeeds) {
  env.BuildSpeedObservation(obs, speed.reads_features());
  speed.Act(*obs, std::span<double>(fractions->data(), obs->rows));
  std::fill(airspeeds->begin(), airspeeds->end(), 0.0);
  const double v_max = env.max_airspeed_mpm();
  for (int r = 0; r < obs->rows; ++r) (*airspeeds)[obs->uav[r]] = (*fractions)[r] * v_max;
  env.MicroStep(*airspeeds);
}

}  // namespace tsrl
