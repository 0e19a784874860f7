#include "core/policy/heuristics.h"

#include <gtest/gtest.h>

namespace tsrl {
namespace {

// 3 UAVs x 3 tasks with hand-set masks and costs.
DispatchObservation Obs() {
  DispatchObservation obs;
  obs.Resize(3, 3);
  auto set = [&](int i, int j, float added, float dist) {
    obs.pair_mask[i * 4 + j + 1] = 1;
    obs.pair_mask[i * 4] = 1;
    obs.uav_mask[i] = 1;
    obs.added_distance_m[i * 3 + j] = added;
    obs.distance_m[i * 3 + j] = dist;
  };
  set(0, 0, 900, 100);  // UAV 0 carries an order
  set(0, 2, 50, 4000);
  set(2, 1, 300, 200);
  set(2, 2, 700, 3000);
  obs.carrying[0] = 1;
  obs.any_valid = true;
  return obs;
}

TEST(SensingFirstGreedy, TakesTheLeastAddedDistanceEvenFromABusyUav) {
  MacroAction a = SensingFirstGreedy().Decide(Obs());
  EXPECT_EQ(a.uav, 0);
  EXPECT_EQ(a.task, 2);
}

TEST(DeliveryFirstGreedy, SkipsCarryingUavsAndTakesTheNearestTask) {
  MacroAction a = DeliveryFirstGreedy().Decide(Obs());
  EXPECT_EQ(a.uav, 2);
  EXPECT_EQ(a.task, 1);
}

TEST(DeliveryFirstGreedy, DeclinesWhenOnlyCarryingUavsAreValid) {
  DispatchObservation obs = Obs();
  obs.carrying[2] = 1;
  MacroAction a = DeliveryFirstGreedy().Decide(obs);
  EXPECT_EQ(a.task, MacroAction::kNoTask);
}

TEST(RandomDispatcher, DrawsOnlyValidPairsUniformlyAndReproducibly) {
  DispatchObservation obs = Obs();
  RandomDispatcher r;
  r.Reset(7);
  std::map<std::pair<int, int>, int> counts;
  std::vector<MacroAction> first;
  for (int k = 0; k < 4000; ++k) {
    MacroAction a = r.Decide(obs);
    ASSERT_TRUE(obs.PairValid(a.uav, a.task));
    ++counts[{a.uav, a.task}];
    if (k < 20) first.push_back(a);
  }
  EXPECT_EQ(counts.size(), 4u);
  for (auto& [pair, n] : counts) EXPECT_NEAR(n, 1000, 120);
  RandomDispatcher again;
  again.Reset(7);
  for (const auto& a : first) {
    MacroAction b = again.Decide(obs);
    EXPECT_EQ(a.uav, b.uav);
    EXPECT_EQ(a.task, b.task);
  }
}

TEST(MaxSpeed, AlwaysFliesAndPlansAtVmax) {
  MaxSpeedController c;
  EXPECT_EQ(c.planning_fraction(), 1.0);
  SpeedObservation obs;
  obs.rows = 3;
  std::vector<double> f(3, 0);
  c.Act(obs, f);
  EXPECT_EQ(f, (std::vector<double>{1, 1, 1}));
}

}  // namespace
}  // namespace tsrl
