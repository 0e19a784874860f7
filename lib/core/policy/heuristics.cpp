#include "core/policy/heuristics.h"

#include <limits>

#include "core/policy/learned_speed.h"
#include "core/policy/model_store.h"
#include "core/policy/tuned_speed.h"
#include "core/util/error.h"
#include "core/util/rng.h"

namespace tsrl {

MacroAction NullActionFor(const DispatchObservation& obs) {
  for (int i = 0; i < obs.num_uavs; ++i)
    if (obs.uav_mask[i]) return {i, MacroAction::kNoTask};
  return {};
}

void RandomDispatcher::Reset(uint64_t episode_seed) {
  state_ = DeriveSeed(episode_seed, {HashString("random-dispatcher")});
}

MacroAction RandomDispatcher::Decide(const DispatchObservation& obs) {
  pairs_.clear();
  for (int i = 0; i < obs.num_uavs; ++i)
    for (int j = 0; j < obs.num_tasks; ++j)
      if (obs.PairValid(i, j)) pairs_.push_back(i * obs.num_tasks + j);
  if (pairs_.empty()) return NullActionFor(obs);
  Rng rng(SplitMix64(state_));  // one fresh draw per decision; the stream is per episode
  int k = pairs_[rng.UniformInt(pairs_.size())];
  return {k / obs.num_tasks, k % obs.num_tasks};
}

MacroAction SensingFirstGreedy::Decide(const DispatchObservation& obs) {
  MacroAction best = NullActionFor(obs);
  float best_cost = std::numeric_limits<float>::infinity();
  for (int i = 0; i < obs.num_uavs; ++i)
    for (int j = 0; j < obs.num_tasks; ++j) {
      if (!obs.PairValid(i, j)) continue;
      float cost = obs.added_distance_m[size_t(i) * obs.num_tasks + j];
      if (cost < best_cost) {
        best_cost = cost;
        best = {i, j};
      }
    }
  return best;
}

MacroAction DeliveryFirstGreedy::Decide(const DispatchObservation& obs) {
  MacroAction best = NullActionFor(obs);
  float best_dist = std::numeric_limits<float>::infinity();
  for (int i = 0; i < obs.num_uavs; ++i) {
    if (obs.carrying[i]) continue;
    for (int j = 0; j < obs.num_tasks; ++j) {
      if (!obs.PairValid(i, j)) continue;
      float d = obs.distance_m[size_t(i) * obs.num_tasks + j];
      if (d < best_dist) {
        best_dist = d;
        best = {i, j};
      }
    }
  }
  return best;
}

// The order each greedy rule prefers, as a planner over it tries them: the least added distance
// (SFG); the nearest task, UAVs carrying an order last (DFG never gives them one).
bool SensingFirstGreedy::RankPairs(const DispatchObservation& obs, std::vector<float>* scores) {
  scores->resize(obs.added_distance_m.size());
  for (size_t k = 0; k < scores->size(); ++k) (*scores)[k] = -obs.added_distance_m[k];
  return true;
}

bool DeliveryFirstGreedy::RankPairs(const DispatchObservation& obs, std::vector<float>* scores) {
  scores->resize(obs.distance_m.size());
  const float never = -std::numeric_limits<float>::max();
  for (int i = 0; i < obs.num_uavs; ++i)
    for (int j = 0; j < obs.num_tasks; ++j) {
      const size_t k = size_t(i) * obs.num_tasks + j;
      (*scores)[k] = obs.carrying[i] ? never : -obs.distance_m[k];
    }
  return true;
}

void ConstantSpeedController::Act(const SpeedObservation& obs, std::span<double> fraction) {
  for (int r = 0; r < obs.rows; ++r) fraction[r] = fraction_;
}

void RegisterHeuristics(std::map<std::string, DispatcherFactory>* dispatchers,
                        std::map<std::string, SpeedControllerFactory>* speeds,
                        std::vector<MethodSpec>* methods) {
  (*dispatchers)["random"] = [](const ComponentContext&) {
    return std::make_unique<RandomDispatcher>();
  };
  (*dispatchers)["sfg"] = [](const ComponentContext&) {
    return std::make_unique<SensingFirstGreedy>();
  };
  (*dispatchers)["dfg"] = [](const ComponentContext&) {
    return std::make_unique<DeliveryFirstGreedy>();
  };
  (*speeds)["max"] = [](const ComponentContext&) { return std::make_unique<MaxSpeedController>(); };
  (*speeds)["fixed"] = [](const ComponentContext& c) {
    return std::make_unique<ConstantSpeedController>(c.config->low.fixed_speed_fraction);
  };
  (*speeds)["learned"] = [](const ComponentContext& c) -> std::unique_ptr<SpeedController> {
    if (c.low_dir.empty())
      throw UsageError("the learned speed controller needs a train-low folder (--low DIR)");
    return std::make_unique<LearnedSpeedController>(c.models ? c.models->Low(c.low_dir)
                                                             : LowModel::Load(c.low_dir));
  };
  (*speeds)["tuned"] = [](const ComponentContext& c) -> std::unique_ptr<SpeedController> {
    if (c.tuned_dir.empty())
      throw UsageError("the tuned speed controller needs a tune-speed folder (--tuned DIR)");
    return std::make_unique<ConstantSpeedController>(
        TunedFractionFor(ReadTunedSpeeds(c.tuned_dir), c.config->uav.count, c.tuned_dir));
  };
  methods->push_back(
      {"Random", "random", "max", true, "uniform over valid (UAV, task) pairs", {}, "", ""});
  methods->push_back(
      {"SFG", "sfg", "max", true, "sensing-first greedy: least added distance", {}, "", ""});
  methods->push_back(
      {"DFG", "dfg", "max", true, "delivery-first greedy: nearest task, free UAVs", {}, "", ""});
}

}  // namespace tsrl
