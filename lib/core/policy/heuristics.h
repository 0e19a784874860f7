#pragma once
// The heuristic dispatchers (docs/methods.md §2-4) and the `max` speed controller.
//
//   Random: uniform over the valid (UAV, task) pairs (never the null action when a pair exists).
//   SFG (sensing-first greedy): the valid pair with the least added travel distance; busy UAVs,
//        including ones carrying an order, are allowed.
//   DFG (delivery-first greedy): only UAVs not carrying an order; the nearest task.
//   max: always v_max, planning at v_max.
// The registry also gets `learned` (learned_speed.h) from here.

#include <map>
#include <string>
#include <vector>

#include "core/policy/registry.h"

namespace tsrl {

class RandomDispatcher : public Dispatcher {
 public:
  void Reset(uint64_t episode_seed) override;
  MacroAction Decide(const DispatchObservation& obs) override;
  void SaveState(ByteWriter* out) const override { out->Put(state_); }
  void LoadState(ByteReader* in) override { state_ = in->Get<uint64_t>(); }

 private:
  uint64_t state_ = 0;
  std::vector<int> pairs_;
};

class SensingFirstGreedy : public Dispatcher {
 public:
  MacroAction Decide(const DispatchObservation& obs) override;
  bool RankPairs(const DispatchObservation& obs, std::vector<float>* scores) override;
};

class DeliveryFirstGreedy : public Dispatcher {
 public:
  MacroAction Decide(const DispatchObservation& obs) override;
  bool RankPairs(const DispatchObservation& obs, std::vector<float>* scores) override;
};

// A constant airspeed fraction, planned at the same fraction: `max` is fraction 1, `fixed`
// is low.fixed_speed_fraction (a reference for what a learned controller adds).
class ConstantSpeedController : public SpeedController {
 public:
  explicit ConstantSpeedController(double fraction) : fraction_(fraction) {}
  double planning_fraction() const override { return fraction_; }
  bool reads_features() const override { return false; }
  void Act(const SpeedObservation& obs, std::span<double> fraction) override;

 private:
  double fraction_;
};

class MaxSpeedController : public ConstantSpeedController {
 public:
  MaxSpeedController() : ConstantSpeedController(1.0) {}
};

// The first valid UAV with the null action (what a dispatcher returns when it declines).
MacroAction NullActionFor(const DispatchObservation& obs);

// Called once by the registry.
void RegisterHeuristics(std::map<std::string, DispatcherFactory>* dispatchers,
                        std::map<std::string, SpeedControllerFactory>* speeds,
                        std::vector<MethodSpec>* methods);

}  // namespace tsrl
