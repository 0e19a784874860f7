#pragma once
// The planner's results as plain data (docs/model.md §8, §9): a costed route and insertions.
// Kept apart from route_planner.h so observation buffers can hold them without pulling in the
// planner's dependencies.

#include <vector>

#include "core/sim/types.h"

namespace tsrl {

// A UAV's remaining route, costed: points[0] is the UAV's position, points[k] = route[k-1]; an
// idle UAV has the virtual route [depot]. Buffers are sized once (Reserve) and reused.
struct RoutePlan {
  int num_points = 0;
  int first_insert = 0;  // insertion positions start here (after a task being hovered)
  double total_length = 0;
  std::vector<Vec2> points;
  std::vector<double> leg_length;
  // Per plan (0 = planning airspeed, 1 = v_max): leg energies points[k] -> points[k+1], the
  // time of leaving points[k], the total.
  std::vector<double> leg_energy[2], depart_time[2];
  double total[2] = {0, 0};
  double hover_energy = 0;  // of one sensing stop under `wind`
  int chosen = 0;           // the plan the current route gets
  Vec2 wind;                // the wind the route was costed under (m/min)

  void Reserve(int max_route) {
    points.resize(max_route + 1);
    leg_length.resize(max_route + 1);
    for (int f = 0; f < 2; ++f) {
      leg_energy[f].resize(max_route + 1);
      depart_time[f].resize(max_route + 1);
    }
  }
  double chosen_energy() const { return total[chosen]; }
};

// The cheapest insertion of one task into one route.
struct Insertion {
  int position = -1;    // insert before route[position]; -1 when there is none
  double added_m = 0;   // added distance
  double direct_m = 0;  // straight-line distance from the UAV (or the hovered task) to the task
  bool feasible = false;
};

// A round trip depot -> task -> depot, the insertion every idle UAV gets; identical for all of
// them, so costed once per observation.
struct DepotInsertion {
  double distance = 0, energy = 0, arrival = 0;  // under the plan the round trip gets
};

}  // namespace tsrl
