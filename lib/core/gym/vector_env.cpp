#include "core/gym/vector_env.h"

#include <algorithm>
#include <cstring>

#include "core/util/byte_stream.h"
#include "core/util/civil_time.h"
#include "core/util/error.h"
#include "core/util/rng.h"
#include "core/util/worker_pool.h"

namespace tsrl {

// One environment: the simulator, its day, its speed controller and the episode schedule.
struct VectorDispatchEnv::Slot {
  Slot(const Config& config) : env(config), meter(config, config.reward.lambda_shape) {}

  SensingEnv env;
  std::unique_ptr<SpeedController> speed;
  DayScenario day;
  EpisodeKey key;
  DispatchObservation obs;
  SpeedObservation speed_obs;
  std::vector<double> fractions, airspeeds;
  MacroRewardMeter meter;
  Rng rng;                // draws the days and episode seeds of this environment
  size_t next_fixed = 0;  // the next entry of options.episodes (fixed schedule)
  // The step being played.
  MacroRewardParts reward;
  bool terminated = false;
  std::vector<FinishedEpisode> finished;  // in this step (or reset)
  std::string saved;                      // the simulator before a list of decisions, to undo it
  bool applied = false;
};

namespace {

bool HasDate(const std::vector<CityDay>& days, Date date) {
  return std::any_of(days.begin(), days.end(), [&](const CityDay& d) { return d.date == date; });
}

std::string PairText(const MacroAction& a) {
  return "(" + std::to_string(a.uav) + ", " +
         (a.task == MacroAction::kNoTask ? std::string("null") : std::to_string(a.task)) + ")";
}

// Why `action` is not allowed by `obs`, or "" when it is.
std::string Refusal(const DispatchObservation& obs, const MacroAction& a) {
  if (a.uav < 0 || a.uav >= obs.num_uavs)
    return "UAV " + std::to_string(a.uav) + " is out of range [0, " + std::to_string(obs.num_uavs) +
           ")";
  if (a.task != MacroAction::kNoTask && (a.task < 0 || a.task >= obs.num_tasks))
    return "task " + std::to_string(a.task) + " is out of range [0, " +
           std::to_string(obs.num_tasks) + ") (-1 is the null action)";
  if (!obs.uav_mask[a.uav])
    return "UAV " + std::to_string(a.uav) + " has no valid task now (uav_mask is false)";
  if (a.task == MacroAction::kNoTask) return "";
  if (!obs.task_mask[a.task])
    return "task " + std::to_string(a.task) +
           " is not open now (taken, done, expired or not yet in its window)";
  if (!obs.PairValid(a.uav, a.task))
    return "UAV " + std::to_string(a.uav) + " cannot take task " + std::to_string(a.task) +
           " (pair_mask is false: not feasible on its battery or route)";
  return "";
}

template <class T>
void CopyOut(const std::vector<T>& from, T* to, size_t e) {
  if (to) std::memcpy(to + e * from.size(), from.data(), from.size() * sizeof(T));
}

constexpr int kMaxEnvs = 100'000;
constexpr int kMaxThreads = 256;

}  // namespace

VectorDispatchEnv::VectorDispatchEnv(std::shared_ptr<const ScenarioSource> source,
                                     const Config& config, VectorEnvOptions options)
    : source_(std::move(source)), config_(config), options_(std::move(options)) {
  // An environment takes about 60 kB at 20 UAVs x 20 tasks: a typo's 10**9 must not exhaust
  // the machine. Threads: the CLI's --threads range.
  if (options_.num_envs < 1 || options_.num_envs > kMaxEnvs)
    throw UsageError("num_envs must be in [1, " + std::to_string(kMaxEnvs) + "], not " +
                     std::to_string(options_.num_envs));
  if (options_.threads < 1 || options_.threads > kMaxThreads)
    throw UsageError("threads must be in [1, " + std::to_string(kMaxThreads) + "], not " +
                     std::to_string(options_.threads));
  if (config_.sensing.count < 1)
    throw UsageError("sensing.count is 0: a dispatch environment needs sensing tasks");
  const auto& city_days = source_->city().days;
  for (const auto& key : options_.episodes)
    if (!HasDate(city_days, key.date))
      throw UsageError("episode " + FormatIsoDate(key.date) + " seed " + std::to_string(key.seed) +
                       ": the city has no such day");
  days_ = source_->Days(options_.split);
  if (days_.empty() && options_.episodes.empty())
    throw UsageError(std::string("the city has no ") + SplitName(options_.split) + " days");
  ComponentContext context;
  context.config = &config_;
  context.low_dir = options_.low_dir;
  context.tuned_dir = options_.tuned_dir;
  for (int e = 0; e < options_.num_envs; ++e) {
    auto slot = std::make_unique<Slot>(config_);
    slot->speed = MakeSpeedController(options_.speed, context);
    slot->speed_obs.Reserve(config_.uav.count);
    slot->fractions.resize(config_.uav.count);
    slot->airspeeds.resize(config_.uav.count);
    envs_.push_back(std::move(slot));
  }
  pool_ = std::make_unique<WorkerPool>(std::min(options_.threads, options_.num_envs));
}

VectorDispatchEnv::~VectorDispatchEnv() = default;

const DispatchObservation& VectorDispatchEnv::observation(int e) const { return envs_[e]->obs; }

void VectorDispatchEnv::ForEachEnv(const std::function<void(int)>& work) {
  pool_->ParallelFor(envs_.size(), [&](size_t e) { work(static_cast<int>(e)); });
}

void VectorDispatchEnv::Reset(std::optional<uint64_t> seed, const VectorEnvBuffers& out) {
  // Gymnasium's rule: a seed restarts the draw; without one the draw goes on (the first reset
  // starts it from the constructor's seed).
  if (seed || !seeded_) {
    if (seed) options_.seed = *seed;
    for (int e = 0; e < num_envs(); ++e) {
      Slot& slot = *envs_[e];
      // Each environment its own stream: what it plays does not depend on the others or on
      // the thread count.
      slot.rng.Seed(
          DeriveSeed(options_.seed, {HashString("vector-env"), static_cast<uint64_t>(e)}));
      slot.next_fixed = FirstFixed(e);
    }
    seeded_ = true;
  }
  started_ = false;  // until every environment is at a decision point
  ForEachEnv([&](int e) {
    Slot& slot = *envs_[e];
    slot.finished.clear();
    slot.reward = {};
    StartEpisode(slot, e);
    slot.terminated = false;
    Write(e, out);
  });
  CollectFinished();
  started_ = true;
}

size_t VectorDispatchEnv::FirstFixed(int e) const {
  return options_.episodes.empty() ? 0 : size_t(e) % options_.episodes.size();
}

void VectorDispatchEnv::CollectFinished() {
  finished_.clear();
  for (const auto& slot : envs_)
    finished_.insert(finished_.end(), slot->finished.begin(), slot->finished.end());
}

void VectorDispatchEnv::StartEpisode(Slot& slot, int e) {
  // A day on which no UAV can ever take a task (a small fleet busy with deliveries all day,
  // say) has no decision point: it is played to its end, reported as finished, and the next
  // day starts. Only a world in which that is true of every day is an error.
  constexpr int kMaxDaysWithoutDecision = 1000;
  for (int played = 0; played < kMaxDaysWithoutDecision; ++played) {
    if (!options_.episodes.empty()) {
      // Environment e's own list: entries e, e + num_envs, ..., then e again.
      slot.key = options_.episodes[slot.next_fixed];
      slot.next_fixed += envs_.size();
      if (slot.next_fixed >= options_.episodes.size()) slot.next_fixed = FirstFixed(e);
    } else {
      slot.key.date = days_[slot.rng.UniformInt(days_.size())];
      slot.key.seed = slot.rng.NextU64() >> 33;  // 31 bits: printable, and valid for --seeds
    }
    slot.day = source_->Make(slot.key.date, slot.key.seed);
    slot.env.set_planning_airspeed(slot.speed->planning_fraction() * slot.env.max_airspeed_mpm());
    slot.env.Reset(slot.day);
    slot.speed->Reset(slot.day.seed);
    slot.env.BuildDispatchObservation(&slot.obs);
    slot.terminated = false;
    if (!slot.obs.any_valid) FlyToDecision(slot);
    if (!slot.terminated) return;
    slot.finished.push_back({e, slot.key, slot.env.metrics()});
  }
  throw RuntimeError("environment " + std::to_string(e) + ": " +
                     std::to_string(kMaxDaysWithoutDecision) +
                     " days in a row had no decision point (no UAV could take any task all "
                     "day); check uav.count and sensing.count");
}

// EpisodeRunner's loop from a macro step whose decisions are made to the next macro step that
// needs one, or to the day's end.
void VectorDispatchEnv::FlyToDecision(Slot& slot) {
  SensingEnv& env = slot.env;
  do {
    FlyMicroStep(env, *slot.speed, &slot.speed_obs, &slot.fractions, &slot.airspeeds);
    if (env.done()) {
      slot.terminated = true;
      return;
    }
    if (env.at_macro_step()) env.BuildDispatchObservation(&slot.obs);
  } while (!env.at_macro_step() || !slot.obs.any_valid);
}

std::string VectorDispatchEnv::CheckAndApplyList(Slot& slot, const std::vector<MacroAction>& list,
                                                 int* refused) {
  slot.applied = false;
  if (list.size() == 1) {  // checked against the observation; applied once all are checked
    *refused = 0;
    return Refusal(slot.obs, list[0]);
  }
  const size_t cap = size_t(slot.obs.num_uavs) + slot.obs.num_tasks;
  if (list.size() > cap) {
    *refused = static_cast<int>(cap);
    return "more decisions than UAVs + tasks (" + std::to_string(cap) + ")";
  }
  if (list.empty()) return "";
  ByteWriter state;
  slot.env.SaveState(&state);
  slot.saved = state.bytes();
  slot.applied = true;
  for (size_t k = 0; k < list.size(); ++k) {
    std::string why = slot.obs.any_valid ? Refusal(slot.obs, list[k])
                                         : "no UAV has a valid task after the decisions before it";
    if (!why.empty()) {
      *refused = static_cast<int>(k);
      return why;
    }
    slot.env.ApplyDispatch(list[k], &slot.obs);
    if (list[k].task != MacroAction::kNoTask) slot.env.BuildDispatchObservation(&slot.obs);
    slot.obs.decision = static_cast<int>(k) + 1;
  }
  return "";
}

void VectorDispatchEnv::Restore(Slot& slot) {
  if (!slot.applied) return;
  ByteReader in(slot.saved, "the environment's state before the refused decisions");
  slot.env.LoadState(slot.day, &in);
  slot.env.BuildDispatchObservation(&slot.obs);
  slot.obs.decision = 0;
  slot.applied = false;
}

void VectorDispatchEnv::Step(const std::vector<std::vector<MacroAction>>& actions,
                             const VectorEnvBuffers& out) {
  if (!started_)
    throw UsageError(seeded_ ? "the last step or reset failed: call reset() before step()"
                             : "call reset() before step()");
  if (static_cast<int>(actions.size()) != num_envs())
    throw InvalidAction("step needs one action per environment: " + std::to_string(num_envs()) +
                        " environments, " + std::to_string(actions.size()) + " actions");
  // Every environment's decisions are checked (lists of several applied, to check each against
  // the state the previous one left) before any is flown; a refusal undoes them all.
  std::vector<std::string> why(envs_.size());
  std::vector<int> refused(envs_.size(), 0);
  started_ = false;  // anything but a refusal from here on leaves the environments half-stepped
  ForEachEnv([&](int e) { why[e] = CheckAndApplyList(*envs_[e], actions[e], &refused[e]); });
  for (int e = 0; e < num_envs(); ++e) {
    if (why[e].empty()) continue;
    ForEachEnv([&](int k) { Restore(*envs_[k]); });
    const auto& list = actions[e];
    std::string decision = list.size() == 1 ? "action " + PairText(list[0])
                                            : "decision " + std::to_string(refused[e]) + " " +
                                                  (refused[e] < static_cast<int>(list.size())
                                                       ? PairText(list[refused[e]])
                                                       : std::string());
    started_ = true;
    throw InvalidAction("env " + std::to_string(e) + ": " + decision + " refused: " + why[e] +
                        "; no environment was changed");
  }
  ForEachEnv([&](int e) {
    Slot& slot = *envs_[e];
    if (actions[e].size() == 1) slot.env.ApplyDispatch(actions[e][0], &slot.obs);
    slot.applied = false;
    // From the decisions made, as train-high measures it: an assignment that sends an idle UAV
    // out is not a step away from its target.
    slot.meter.Begin(slot.env);
    slot.obs.decision = 0;
    slot.terminated = false;
    slot.finished.clear();
    FlyToDecision(slot);
    slot.reward = slot.meter.End(slot.env);
    const bool ended = slot.terminated;
    if (ended) {
      slot.finished.push_back({e, slot.key, slot.env.metrics()});
      StartEpisode(slot, e);
    }
    slot.terminated = ended;
    Write(e, out);
  });
  CollectFinished();
  started_ = true;
}

void VectorDispatchEnv::Write(int e, const VectorEnvBuffers& out) const {
  const Slot& slot = *envs_[e];
  const DispatchObservation& obs = slot.obs;
  CopyOut(obs.uav, out.uav, e);
  CopyOut(obs.task, out.task, e);
  CopyOut(obs.global, out.global, e);
  CopyOut(obs.uav_mask, out.uav_mask, e);
  CopyOut(obs.task_mask, out.task_mask, e);
  CopyOut(obs.pair_mask, out.pair_mask, e);
  CopyOut(obs.carrying, out.carrying, e);
  CopyOut(obs.added_distance_m, out.added_distance_m, e);
  CopyOut(obs.distance_m, out.distance_m, e);
  auto put = [e](auto* to, auto value) {
    if (to) to[e] = value;
  };
  const EpisodeMetrics& m = slot.env.metrics();
  put(out.reward, slot.reward.profit);
  put(out.reward_timeout, slot.reward.timeout);
  put(out.reward_shape, slot.reward.shape);
  put(out.terminated, static_cast<uint8_t>(slot.terminated));
  put(out.profit, m.profit);
  put(out.sensing_profit, m.sensing_profit);
  put(out.delivery_profit, m.delivery_profit);
  put(out.energy_cost, m.energy_cost);
  put(out.time_min, slot.env.now());
  put(out.micro_step, static_cast<int32_t>(slot.env.step()));
  put(out.day, static_cast<int32_t>(slot.key.date.days));
  put(out.episode_seed, static_cast<int64_t>(slot.key.seed));
}

}  // namespace tsrl
