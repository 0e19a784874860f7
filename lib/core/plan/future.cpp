#include "core/plan/future.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/sim/env.h"
#include "core/util/rng.h"

namespace tsrl {

const char* FutureKindName(FutureKind kind) {
  return kind == FutureKind::kClairvoyant ? "clairvoyant" : "sampled";
}

std::vector<Date> SampledFutureDays(const ScenarioSource& source, Date date, uint64_t seed,
                                    int count) {
  std::vector<Date> pool = source.Days(DaySplit::kTrain);
  std::erase(pool, date);  // a train episode's own day would be its future
  Rng rng(DeriveSeed(seed, {uint64_t(uint32_t(date.days)), HashString("rollout-future")}));
  // A partial Fisher-Yates shuffle: the first `count` days of a random order.
  const size_t n = std::min<size_t>(std::max(count, 0), pool.size());
  for (size_t k = 0; k < n; ++k) std::swap(pool[k], pool[k + rng.UniformInt(pool.size() - k)]);
  pool.resize(n);
  return pool;
}

namespace {

// The episode's own day, as it will be.
class ClairvoyantFuture : public Future {
 public:
  void Start(const SensingEnv& live) override { day_ = &live.day(); }
  void Prepare(const SensingEnv&) override {}
  int count() const override { return 1; }
  const DayScenario& day(int) const override { return *day_; }

 private:
  const DayScenario* day_ = nullptr;
};

// What is known now, continued by train days: reads the live episode through KnownSoFar only.
class SampledFuture : public Future {
 public:
  SampledFuture(const PlanSpec& spec, const ScenarioSource* source) : spec_(spec), source_(source) {
    if (!source_) throw std::invalid_argument("a sampled future needs the city's scenarios");
  }

  void Start(const SensingEnv& live) override {
    live.KnownSoFar(&known_);
    samples_.clear();
    for (Date d : SampledFutureDays(*source_, known_.date, known_.seed, spec_.samples))
      samples_.push_back(source_->Make(d, known_.seed));
    if (samples_.empty())
      throw std::invalid_argument("a sampled future needs train days besides the episode's own");
    forks_.resize(samples_.size());
  }

  void Prepare(const SensingEnv& live) override {
    const double now = live.now(), dt = live.config().sim.micro_step_min;
    for (size_t k = 0; k < samples_.size(); ++k) {
      DayScenario& fork = forks_[k];
      live.KnownSoFar(&fork);
      const DayScenario& sample = samples_[k];
      for (const SimOrder& order : sample.orders)
        if (order.release_min > now) fork.orders.push_back(order);
      // The wind from the next micro step on: persistence fading into the sampled day.
      const int step = live.step();
      const Vec2 now_wind = fork.wind_mpm.back();
      fork.wind_ms.clear();  // forks are never traced
      for (size_t s = step + 1; s < sample.wind_mpm.size(); ++s) {
        const double a = std::exp(-double(s - step) * dt / spec_.forecast_tau_min);
        fork.wind_mpm.push_back(now_wind * a + sample.wind_mpm[s] * (1 - a));
      }
    }
  }

  int count() const override { return static_cast<int>(forks_.size()); }
  const DayScenario& day(int k) const override { return forks_[k]; }

 private:
  PlanSpec spec_;
  const ScenarioSource* source_;
  DayScenario known_;
  std::vector<DayScenario> samples_, forks_;
};

}  // namespace

std::unique_ptr<Future> MakeFuture(const PlanSpec& spec, const ScenarioSource* source) {
  if (spec.future == FutureKind::kClairvoyant) return std::make_unique<ClairvoyantFuture>();
  return std::make_unique<SampledFuture>(spec, source);
}

}  // namespace tsrl
