#pragma once
// Per-UAV decision events inside a macro step, for the methods where every valid UAV is an agent
// that decides in turn (DECO's encounter events, DyPS's agents): the first decision of a macro
// step goes to the lowest-indexed valid UAV, each later one to the next valid UAV after it.

#include "core/sim/observation.h"

namespace tsrl {

class UavEvents {
 public:
  // The UAV of this decision (-1 when no valid one is left); afterwards, More() says whether
  // another valid UAV follows it in this macro step.
  int Next(const DispatchObservation& obs) {
    if (obs.decision == 0) cursor_ = -1;
    int event = -1;
    for (int i = cursor_ + 1; i < obs.num_uavs && event < 0; ++i)
      if (obs.uav_mask[i]) event = i;
    more_ = false;
    for (int i = event + 1; event >= 0 && i < obs.num_uavs && !more_; ++i)
      more_ = obs.uav_mask[i] != 0;
    if (event >= 0) cursor_ = event;
    return event;
  }
  bool More() const { return more_; }

 private:
  int cursor_ = -1;
  bool more_ = false;
};

}  // namespace tsrl
