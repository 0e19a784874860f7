#include "core/eval/episode.h"

#include <chrono>

namespace tsrl {

EpisodeRunner::EpisodeRunner(SensingEnv* env, Dispatcher* dispatcher, SpeedController* speed)
    : env_(env), dispatcher_(dispatcher), speed_(speed) {
  speed_obs_.Reserve(env->num_uavs());
  fractions_.resize(env->num_uavs());
  airspeeds_.resize(env->num_uavs());
}

EpisodeOutcome EpisodeRunner::Run(const DayScenario& day, EventSink* sink) {
  EpisodeOutcome out;
  env_->set_planning_airspeed(speed_->planning_fraction() * env_->max_airspeed_mpm());
  env_->set_event_sink(sink);
  env_->Reset(day);
  dispatcher_->Reset(day.seed);
  speed_->Reset(day.seed);
  const double v_max = env_->max_airspeed_mpm();
  using Clock = std::chrono::steady_clock;
  while (!env_->done()) {
    if (env_->at_macro_step()) {
      auto t0 = Clock::now();
      env_->BuildDispatchObservation(&obs_);
      if (obs_.any_valid) {
        MacroAction action = dispatcher_->Decide(obs_);
        auto t1 = Clock::now();
        out.decision_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
        env_->ApplyDispatch(action, &obs_);
      }
    }
    env_->BuildSpeedObservation(&speed_obs_);
    speed_->Act(speed_obs_, std::span<double>(fractions_.data(), speed_obs_.rows));
    std::fill(airspeeds_.begin(), airspeeds_.end(), 0.0);
    for (int r = 0; r < speed_obs_.rows; ++r) airspeeds_[speed_obs_.uav[r]] = fractions_[r] * v_max;
    env_->MicroStep(airspeeds_);
  }
  env_->set_event_sink(nullptr);
  out.metrics = env_->metrics();
  return out;
}

}  // namespace tsrl
