#include "core/plan/fork_lookahead.h"

#include <cmath>
#include <stdexcept>

#include "core/policy/dispatch_step.h"
#include "core/util/byte_stream.h"
#include "core/util/worker_pool.h"

namespace tsrl {

// One fork's scratch: built on first use, reused by every later fork on it.
struct ForkingLookahead::Worker {
  explicit Worker(const Config& config) : env(config) {}
  SensingEnv env;
  std::unique_ptr<Dispatcher> base;
  std::unique_ptr<SpeedController> speed;
  DispatchObservation obs;
  SpeedObservation speed_obs;
  std::vector<double> fractions, airspeeds;
};

ForkingLookahead::ForkingLookahead(const Config& config, const SensingEnv* live, PlanSpec spec,
                                   PlanningResources resources)
    : config_(config), live_(live), spec_(std::move(spec)), resources_(std::move(resources)) {
  if (!spec_.make_base || !resources_.make_speed)
    throw std::invalid_argument("a lookahead needs its base dispatcher and speed controller");
  future_ = MakeFuture(spec_, resources_.source);
  if (spec_.horizon_min > 0)
    horizon_steps_ = static_cast<int>(std::ceil(spec_.horizon_min / config_.sim.micro_step_min));
}

ForkingLookahead::~ForkingLookahead() = default;

void ForkingLookahead::Start(uint64_t episode_seed) {
  episode_seed_ = episode_seed;
  future_->Start(*live_);
}

ForkingLookahead::Worker* ForkingLookahead::Acquire() {
  std::lock_guard<std::mutex> lock(mutex_);
  Worker* w = nullptr;
  if (!idle_.empty()) {
    w = idle_.back();
    idle_.pop_back();
  } else {
    workers_.push_back(std::make_unique<Worker>(config_));
    w = workers_.back().get();
    w->speed = resources_.make_speed();
    w->speed_obs.Reserve(w->env.num_uavs());
    w->fractions.resize(w->env.num_uavs());
    w->airspeeds.resize(w->env.num_uavs());
  }
  if (!w->base) w->base = spec_.make_base();
  return w;
}

void ForkingLookahead::DropBases() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& w : workers_) w->base.reset();
}

void ForkingLookahead::Release(Worker* worker) {
  std::lock_guard<std::mutex> lock(mutex_);
  idle_.push_back(worker);
}

double ForkingLookahead::PlayFork(Worker& w, const DayScenario& day, MacroAction first,
                                  const LookaheadQuery& query) {
  SensingEnv& env = w.env;
  env.CopyStateFrom(*live_, day);
  // The base and the speed controller start where the live episode's are: the base from its
  // state after deciding now; speed controllers keep none.
  w.base->Reset(episode_seed_);
  if (query.base_state) {
    ByteReader in(*query.base_state, "the planner's base dispatcher");
    w.base->LoadState(&in);
  }
  w.speed->Reset(episode_seed_);
  const double j_now = env.profit();
  env.ApplyDispatch(first);
  if (query.continue_step && first.task != MacroAction::kNoTask)
    ContinueDispatchStep(env, *w.base, &w.obs, query.next_decision);
  const int end =
      horizon_steps_ > 0 ? std::min(env.num_steps(), env.step() + horizon_steps_) : env.num_steps();
  // This macro step's micro steps (its dispatch is done), then the base's macro steps.
  FlyMicroStep(env, *w.speed, &w.speed_obs, &w.fractions, &w.airspeeds);
  while (!env.done() && env.step() < end) {
    if (env.at_macro_step()) PlayDispatchStep(env, *w.base, &w.obs);
    FlyMicroStep(env, *w.speed, &w.speed_obs, &w.fractions, &w.airspeeds);
  }
  return env.profit() - j_now;
}

void ForkingLookahead::Evaluate(const LookaheadQuery& query, std::span<double> value) {
  if (value.size() != query.firsts.size())
    throw std::invalid_argument("Lookahead::Evaluate: one value per first decision");
  future_->Prepare(*live_);
  const size_t futures = future_->count(), forks = query.firsts.size() * futures;
  per_fork_.assign(forks, 0.0);
  auto play = [&](size_t k) {
    Worker* w = Acquire();
    try {
      per_fork_[k] = PlayFork(*w, future_->day(static_cast<int>(k % futures)),
                              query.firsts[k / futures], query);
    } catch (...) {
      Release(w);
      throw;
    }
    Release(w);
  };
  if (resources_.pool && resources_.pool->threads() > 1 && forks > 1) {
    resources_.pool->ParallelFor(forks, play);
  } else {
    for (size_t k = 0; k < forks; ++k) play(k);
  }
  // The mean over the futures, summed in a fixed order: the same for any thread count.
  for (size_t c = 0; c < query.firsts.size(); ++c) {
    double sum = 0;
    for (size_t f = 0; f < futures; ++f) sum += per_fork_[c * futures + f];
    value[c] = sum / double(futures);
  }
  forks_played_ += static_cast<int64_t>(forks);
}

}  // namespace tsrl
