#include "core/eval/episode.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "core/policy/dispatch_step.h"
#include "core/util/interrupt.h"

namespace tsrl {

EpisodeRunner::EpisodeRunner(SensingEnv* env, Dispatcher* dispatcher, SpeedController* speed)
    : env_(env), dispatcher_(dispatcher), speed_(speed) {
  speed_obs_.Reserve(env->num_uavs());
  fractions_.resize(env->num_uavs());
  airspeeds_.resize(env->num_uavs());
}

EpisodeRunner::~EpisodeRunner() = default;

void EpisodeRunner::EnablePlanning(PlanningResources resources) {
  planning_ = std::move(resources);
  lookahead_.reset();
}

void EpisodeRunner::StartLookahead(const DayScenario& day) {
  const PlanSpec* spec = dispatcher_->plan_spec();
  if (!spec) return;
  if (!planning_)
    throw std::logic_error("a planner's episode needs EpisodeRunner::EnablePlanning first");
  if (!lookahead_)
    lookahead_ = std::make_unique<ForkingLookahead>(env_->config(), env_, *spec, *planning_);
  dispatcher_->SetLookahead(lookahead_.get());
  lookahead_->Start(day.seed);
}

EpisodeOutcome EpisodeRunner::Run(const DayScenario& day, EventSink* sink) {
  EpisodeOutcome out;
  env_->set_planning_airspeed(speed_->planning_fraction() * env_->max_airspeed_mpm());
  env_->set_event_sink(sink);
  env_->Reset(day);
  StartLookahead(day);
  dispatcher_->Reset(day.seed);
  speed_->Reset(day.seed);
  while (!env_->done()) {
    if (env_->at_macro_step()) {
      double us = 0;
      if (PlayDispatchStep(*env_, *dispatcher_, &obs_, &us) > 0) out.decision_us.push_back(us);
    }
    FlyMicroStep(*env_, *speed_, &speed_obs_, &fractions_, &airspeeds_);
  }
  env_->set_event_sink(nullptr);
  out.metrics = env_->metrics();
  return out;
}

std::vector<EpisodeKey> EpisodeGrid(const std::vector<Date>& days, int seeds) {
  std::vector<EpisodeKey> out;
  for (Date d : days)
    for (int s = 0; s < seeds; ++s) out.push_back({d, static_cast<uint64_t>(s)});
  return out;
}

std::vector<EpisodeMetrics> PlayEpisodes(const ScenarioSource& source, const Config& config,
                                         const std::vector<EpisodeKey>& episodes,
                                         const std::function<Components()>& make, int threads) {
  std::vector<EpisodeMetrics> out(episodes.size());
  std::atomic<size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    try {
      Components c = make();
      SensingEnv env(config);
      EpisodeRunner runner(&env, c.dispatcher.get(), c.speed.get());
      for (size_t k = next++; k < episodes.size(); k = next++) {
        CheckInterrupt();
        DayScenario day = source.Make(episodes[k].date, episodes[k].seed);
        out[k] = runner.Run(day).metrics;
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = episodes.size();
    }
  };
  const int n = std::max(1, std::min<int>(threads, static_cast<int>(episodes.size())));
  if (n == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < n; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
  return out;
}

std::vector<double> Profits(const std::vector<EpisodeMetrics>& metrics) {
  std::vector<double> p;
  for (const auto& m : metrics) p.push_back(m.profit);
  return p;
}

}  // namespace tsrl
