// Reading sweep specs: the grid's cells, and the errors a user gets for a spec that cannot run.

#include "core/sweep/sweep_spec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/util/error.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Pair;

SweepSpec Load(const testing::TempDir& dir, const std::string& text) {
  testing::WriteText(dir.File("spec.yaml"), text);
  return LoadSweepSpec(dir.File("spec.yaml"));
}

std::string LoadError(const testing::TempDir& dir, const std::string& text) {
  try {
    Load(dir, text);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "(no error)";
}

constexpr const char* kStages = "stages:\n  city: {preset: shanghai}\n  eval: {baseline: SFG}\n";

TEST(SweepSpec, GridIsTheFullProductWithTheLastKeyFastest) {
  testing::TempDir dir;
  SweepSpec spec =
      Load(dir, std::string(kStages) + "grid:\n  sim.K: [3, 5]\n  sensing.count: [20, 60, 150]\n");
  ASSERT_EQ(spec.points.size(), 6u);
  EXPECT_THAT(spec.keys, ElementsAre("sim.K", "sensing.count"));
  EXPECT_THAT(spec.points[0], ElementsAre(Pair("sim.K", "3"), Pair("sensing.count", "20")));
  EXPECT_THAT(spec.points[2], ElementsAre(Pair("sim.K", "3"), Pair("sensing.count", "150")));
  EXPECT_THAT(spec.points[3], ElementsAre(Pair("sim.K", "5"), Pair("sensing.count", "20")));
  EXPECT_EQ(CellName(7), "cell-0007");
  EXPECT_EQ(CellConfig(spec, spec.points[5]).sensing.count, 150);
  EXPECT_EQ(CellConfig(spec, spec.points[5]).uav.max_speed_kmh,
            LoadConfig({"shanghai"}, {}).uav.max_speed_kmh);  // the city stage's preset
}

TEST(SweepSpec, ExplicitPointsAndStagesRunInPipelineOrder) {
  testing::TempDir dir;
  testing::WriteText(dir.File("meta.yaml"), "city: hangzhou\n");
  testing::WriteText(dir.File("low.yaml"), "hidden: 32\n");
  SweepSpec spec =
      Load(dir, "data: " + dir.path() + "\nlow: " + dir.path() +
                    "\nseeds: [0, 2]\n"
                    "stages:\n  eval: {baseline: [SFG, DFG], uavs: 20}\n  train-high: {}\n"
                    "points:\n  - {sim.K: 3, uav.count: 20}\n  - {sim.K: 7, uav.count: 30}\n");
  ASSERT_EQ(spec.stages.size(), 2u);
  EXPECT_EQ(spec.stages[0].kind, StageKind::kTrainHigh);
  EXPECT_EQ(spec.stages[1].kind, StageKind::kEval);
  EXPECT_THAT(spec.stages[1].flags, ElementsAre(Pair("baseline", "SFG,DFG"), Pair("uavs", "20")));
  EXPECT_THAT(spec.seeds, ElementsAre(0, 2));
  ASSERT_EQ(spec.points.size(), 2u);
  EXPECT_THAT(spec.points[1], ElementsAre(Pair("sim.K", "7"), Pair("uav.count", "30")));
  EXPECT_EQ(spec.data, dir.path());
}

TEST(SweepSpec, RejectsInputFoldersThatAreNotWhatTheyClaim) {
  testing::TempDir dir;
  std::string e = LoadError(dir, "data: " + dir.path() + "\nstages:\n  eval: {}\n");
  EXPECT_THAT(e, HasSubstr("has no meta.yaml"));
  testing::WriteText(dir.File("meta.yaml"), "city: hangzhou\n");
  e = LoadError(dir,
                "data: " + dir.path() + "\nlow: " + dir.path() + "\nstages:\n  train-high: {}\n");
  EXPECT_THAT(e, HasSubstr("has no low.yaml"));
}

TEST(SweepSpec, StagesShareOutputsOnlyAcrossKeysTheyDoNotRead) {
  const SweepPoint point = {{"sim.K", "3"},
                            {"low.ppo.lr", "1e-4"},
                            {"reward.lambda_shape", "2e-4"},
                            {"high.ppo.lr", "3e-4"}};
  EXPECT_THAT(RelevantPart(StageKind::kCity, point), ElementsAre(Pair("sim.K", "3")));
  EXPECT_THAT(RelevantPart(StageKind::kTuneSpeed, point), ElementsAre(Pair("sim.K", "3")));
  EXPECT_THAT(RelevantPart(StageKind::kTrainLow, point),
              ElementsAre(Pair("sim.K", "3"), Pair("low.ppo.lr", "1e-4")));
  EXPECT_EQ(RelevantPart(StageKind::kTrainHigh, point).size(), 4u);
  EXPECT_TRUE(IsShared(StageKind::kTrainLow));
  EXPECT_FALSE(IsShared(StageKind::kTrainHigh));
}

TEST(SweepSpec, RejectsWhatCannotRunNamingTheFileAndKey) {
  testing::TempDir dir;
  const std::string file = dir.File("spec.yaml");
  std::string e = LoadError(dir, std::string(kStages) + "grid:\n  sim.KK: [3, 5]\n");
  EXPECT_THAT(e, HasSubstr(file));
  EXPECT_THAT(e, HasSubstr("sim.KK"));
  e = LoadError(dir, std::string(kStages) + "grid:\n  uav.count: [20, -1]\n");
  EXPECT_THAT(e, HasSubstr("uav.count"));
  e = LoadError(dir, "stages:\n  city: {}\n  train-hi: {}\n");
  EXPECT_THAT(e, HasSubstr("unknown stage 'train-hi'"));
  EXPECT_THAT(e, HasSubstr(file + ":3"));
  e = LoadError(dir, "stages:\n  city: {}\n  eval: {out: x}\n");
  EXPECT_THAT(e, HasSubstr("--out is set by the sweep itself"));
  e = LoadError(dir, "stages:\n  eval: {}\n");
  EXPECT_THAT(e, HasSubstr("no city folder"));
  e = LoadError(dir, "stages:\n  city: {}\n  train-high: {}\n");
  EXPECT_THAT(e, HasSubstr("train-high needs a velocity controller"));
  e = LoadError(dir, std::string(kStages) + "gird:\n  sim.K: [3]\n");
  EXPECT_THAT(e, HasSubstr("unknown field 'gird'"));
  e = LoadError(dir, std::string(kStages) + "grid:\n  sim.K: []\n");
  EXPECT_THAT(e, HasSubstr("needs a non-empty list"));
  testing::WriteText(dir.File("low.yaml"), "hidden: 32\n");
  e = LoadError(dir, "low: " + dir.path() +
                         "\nstages:\n  city: {}\n  train-high: {}\ngrid:\n  low.ppo.lr: [1e-4]\n");
  EXPECT_THAT(e, HasSubstr("changes Stage I"));
  e = LoadError(dir, std::string(kStages) + "points:\n  - {sim.K: 3}\n  - {uav.count: 4}\n");
  EXPECT_THAT(e, HasSubstr("point lacks"));
}

TEST(SweepSpec, CommandLineDataAndSetsComeAfterTheSpec) {
  testing::TempDir dir;
  testing::WriteText(dir.File("meta.yaml"), "city: hangzhou\n");
  testing::WriteText(dir.File("spec.yaml"),
                     std::string(kStages) + "set: [sim.K=3]\ngrid:\n  sensing.count: [20]\n");
  SweepSpec spec = LoadSweepSpec(dir.File("spec.yaml"), {dir.path(), "", {}, {"sim.K=7"}});
  EXPECT_EQ(spec.data, dir.path());
  EXPECT_FALSE(spec.Has(StageKind::kCity));  // a given city folder replaces the city stage
  EXPECT_EQ(CellConfig(spec, spec.points[0]).sim.K, 7);
}

}  // namespace
}  // namespace tsrl
