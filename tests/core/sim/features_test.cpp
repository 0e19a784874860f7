// The named observation columns and their encoders (docs/model.md §13).

#include "core/sim/features.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cctype>
#include <set>
#include <string>

#include "sim_fixture.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using testing::SimConfig;

TEST(FeatureColumns, EveryTableHasOneUniqueSnakeCaseNamePerColumn) {
  struct Table {
    std::span<const FeatureColumn> columns;
    int count;
  };
  for (Table t :
       {Table{UavColumns(), uav_col::kCount}, Table{TaskColumns(), task_col::kCount},
        Table{GlobalColumns(), global_col::kCount}, Table{SpeedColumns(), speed_col::kCount}}) {
    ASSERT_EQ(static_cast<int>(t.columns.size()), t.count);
    std::set<std::string> names;
    for (const auto& c : t.columns) {
      std::string name = c.name;
      EXPECT_TRUE(names.insert(name).second) << name;
      for (char ch : name) EXPECT_TRUE(std::islower(ch) || ch == '_') << name;
      EXPECT_GT(std::string(c.scale).size(), 0u) << name;
      EXPECT_GT(std::string(c.meaning).size(), 0u) << name;
    }
  }
  // The enum names and the column names say the same.
  EXPECT_STREQ(UavColumns()[uav_col::kRouteMargin].name, "route_margin");
  EXPECT_STREQ(UavColumns()[uav_col::kTargetDirY].name, "target_dir_y");
  EXPECT_STREQ(TaskColumns()[task_col::kClosesIn].name, "closes_in");
  EXPECT_STREQ(GlobalColumns()[global_col::kCoverageProgress].name, "coverage_progress");
  EXPECT_STREQ(SpeedColumns()[speed_col::kMarginAtMax].name, "margin_at_max");
}

TEST(FeatureColumns, TheDocsShowTheTablesTheCodeEncodes) {
  std::string docs = testing::ReadText(testing::SourceDir() + "/docs/model.md");
  for (auto columns : {UavColumns(), TaskColumns(), GlobalColumns(), SpeedColumns()})
    EXPECT_THAT(docs, ::testing::HasSubstr(FeatureTableMarkdown(columns)))
        << "docs/model.md §13 is out of date: paste the tables of `tsrl features --markdown`";
}

TEST(FeatureScales, PositionsAreScaledByHalfTheLargerSideOfTheBbox) {
  // Hangzhou: 0.33 deg of latitude = 36.69 km is the larger side; half of it is 18.35 km.
  FeatureScales s = FeatureScales::FromConfig(SimConfig(20, 20));
  EXPECT_NEAR(1 / s.inv_half_size, 0.33 * 6371008.8 * M_PI / 180 / 2, 1.0);
  EXPECT_EQ(s.episode_min, 960);
  EXPECT_EQ(s.v_max_mpm, 500);
}

TEST(FeatureEncoders, UavRowNamesStatusCargoTargetAndMargin) {
  Config c = SimConfig(4, 2);
  FeatureScales s = FeatureScales::FromConfig(c);
  UavState u;
  u.pos = {3000, -4000};
  u.battery_j = 600000;
  u.status = UavStatus::kDelivering;
  u.carried = 0;
  u.route = {{{3000, 0}, WaypointKind::kSensing, 1},
             {{6000, 0}, WaypointKind::kDelivery, 0},
             {{0, 0}, WaypointKind::kDepot, -1}};
  RoutePlan plan;
  plan.total_length = 13000;
  plan.total[0] = 250000;
  plan.total[1] = 300000;
  plan.chosen = 1;
  SimOrder order;
  order.deadline_min = 700;
  float f[uav_col::kCount];
  EncodeUavRow(s, u, plan, &order, 460, f);
  const float h = static_cast<float>(s.inv_half_size);
  EXPECT_FLOAT_EQ(f[uav_col::kPosX], 3000 * h);
  EXPECT_FLOAT_EQ(f[uav_col::kPosY], -4000 * h);
  EXPECT_FLOAT_EQ(f[uav_col::kBattery], 0.6f);
  for (int k = uav_col::kStatusIdle; k <= uav_col::kStatusLowBatteryReturn; ++k)
    EXPECT_EQ(f[k], k == uav_col::kStatusDelivering ? 1.f : 0.f) << k;
  EXPECT_EQ(f[uav_col::kCarrying], 1.f);
  EXPECT_FLOAT_EQ(f[uav_col::kTargetDist], 4000 * h);
  EXPECT_FLOAT_EQ(f[uav_col::kTargetDirX], 0.f);
  EXPECT_FLOAT_EQ(f[uav_col::kTargetDirY], 1.f);
  EXPECT_FLOAT_EQ(f[uav_col::kDeadlineSlack], 240.f / 480);
  EXPECT_FLOAT_EQ(f[uav_col::kRouteLength], 13000 * h);
  EXPECT_FLOAT_EQ(f[uav_col::kSensingQueued], 0.2f);
  EXPECT_FLOAT_EQ(f[uav_col::kRouteMargin], (600000 - 200000 - 300000) / 1e6f);  // chosen plan
}

TEST(FeatureEncoders, SpeedRowSplitsTheWindAlongTheTrackAndClipsMargins) {
  Config c = SimConfig(4, 0);
  FeatureScales s = FeatureScales::FromConfig(c);
  UavState u;
  u.pos = {0, 1000};
  u.battery_j = 250000;
  u.route = {{{0, 6000}, WaypointKind::kDelivery, 0}, {{0, 0}, WaypointKind::kDepot, -1}};
  SpeedRowInputs in;
  in.now = 600;
  in.wind_mpm = {100, -200};  // north-bound track: 200 m/min headwind, 100 m/min from the west
  in.return_energy_j = 30000;
  in.route_margin_j = -5e6;
  in.margin_at_max_j = 12000;
  in.pending_per_uav = 0.5f;
  in.idle_fraction = 0.25f;
  float f[speed_col::kCount];
  EncodeSpeedRow(s, u, in, f);
  EXPECT_FLOAT_EQ(f[speed_col::kWaypointSteps], 2.f);  // 5000 m at 500 m/min = 2 steps of 5 min
  EXPECT_FLOAT_EQ(f[speed_col::kWindAlong], -0.4f);
  EXPECT_FLOAT_EQ(f[speed_col::kWindCross], -0.2f);
  EXPECT_FLOAT_EQ(f[speed_col::kReturnMargin], (250000 - 200000 - 30000) / 1e6f);
  EXPECT_FLOAT_EQ(f[speed_col::kRouteMargin], -1.f);
  EXPECT_EQ(f[speed_col::kCarrying], 0.f);
  EXPECT_EQ(f[speed_col::kLegDelivery], 1.f);
  EXPECT_EQ(f[speed_col::kLegReturn], 0.f);
  EXPECT_FLOAT_EQ(f[speed_col::kDayProgress], 240.f / 960);
  EXPECT_FLOAT_EQ(f[speed_col::kRestRouteLength], static_cast<float>(6000 * s.inv_half_size));
  EXPECT_FLOAT_EQ(f[speed_col::kPendingOrders], 0.5f);
  EXPECT_FLOAT_EQ(f[speed_col::kMarginAtMax], 0.012f);
}

TEST(FeatureEncoders, GlobalVectorAndTaskRowUseTheirScales) {
  Config c = SimConfig(20, 10);
  FeatureScales s = FeatureScales::FromConfig(c);
  GlobalInputs in;
  in.now = 840;
  in.wind_mpm = {250, -100};
  in.pending_orders = 30;
  in.active_tasks = 4;
  in.busy_uavs = 5;
  in.battery_fraction_sum = 15;
  in.phi = 2;
  in.phi_max = 8;
  float g[global_col::kCount];
  EncodeGlobal(s, in, g);
  EXPECT_FLOAT_EQ(g[global_col::kDayProgress], 0.5f);
  EXPECT_FLOAT_EQ(g[global_col::kWindU], 0.5f);
  EXPECT_FLOAT_EQ(g[global_col::kWindV], -0.2f);
  EXPECT_FLOAT_EQ(g[global_col::kPendingOrders], 1.5f);
  EXPECT_FLOAT_EQ(g[global_col::kActiveTasks], 0.4f);
  EXPECT_FLOAT_EQ(g[global_col::kMeanBattery], 0.75f);
  EXPECT_FLOAT_EQ(g[global_col::kBusyFraction], 0.25f);
  EXPECT_FLOAT_EQ(g[global_col::kCoverageProgress], 0.25f);
  SensingTask t;
  t.pos = {0, -3000};
  t.window_start = 600;
  t.window_end = 1080;
  float r[task_col::kCount];
  EncodeTaskRow(s, t, 840, 0.7, r);
  EXPECT_FLOAT_EQ(r[task_col::kOpensIn], -0.25f);
  EXPECT_FLOAT_EQ(r[task_col::kClosesIn], 0.25f);
  EXPECT_FLOAT_EQ(r[task_col::kDepotDist], static_cast<float>(3000 * s.inv_half_size));
  EXPECT_FLOAT_EQ(r[task_col::kCoverageGain], 0.7f);
}

}  // namespace
}  // namespace tsrl
