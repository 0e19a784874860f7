#pragma once
// The heuristic dispatchers of SPEC 4 and the `max` speed controller.
//
//   Random: uniform over the valid (UAV, task) pairs (never the null action when a pair exists).
//   SFG (sensing-first greedy): the valid pair with the least added travel distance; busy UAVs,
//        including ones carrying an order, are allowed.
//   DFG (delivery-first greedy): only UAVs not carrying an order; the nearest task.
//   max: always v_max, planning at v_max.

#include <map>
#include <string>
#include <vector>

#include "core/policy/registry.h"

namespace tsrl {

class RandomDispatcher : public Dispatcher {
 public:
  void Reset(uint64_t episode_seed) override;
  MacroAction Decide(const DispatchObservation& obs) override;

 private:
  uint64_t state_ = 0;
  std::vector<int> pairs_;
};

class SensingFirstGreedy : public Dispatcher {
 public:
  MacroAction Decide(const DispatchObservation& obs) override;
};

class DeliveryFirstGreedy : public Dispatcher {
 public:
  MacroAction Decide(const DispatchObservation& obs) override;
};

class MaxSpeedController : public SpeedController {
 public:
  double planning_fraction() const override { return 1.0; }
  void Act(const SpeedObservation& obs, std::span<double> fraction) override;
};

// The first valid UAV with the null action (what a dispatcher returns when it declines).
MacroAction NullActionFor(const DispatchObservation& obs);

// Called once by the registry.
void RegisterHeuristics(std::map<std::string, DispatcherFactory>* dispatchers,
                        std::map<std::string, SpeedControllerFactory>* speeds,
                        std::vector<MethodSpec>* methods);

}  // namespace tsrl
