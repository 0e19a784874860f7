// Reading sweep specs: the grid's cells, and the errors a user gets for a spec that cannot run.

#include "core/sweep/sweep_spec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <csignal>

#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Pair;

SweepSpec Load(const testing::TempDir& dir, const std::string& text,
               const SweepOverrides& overrides = {}) {
  testing::WriteText(dir.File("spec.yaml"), text);
  return LoadSweepSpec(dir.File("spec.yaml"), overrides);
}

std::string LoadError(const testing::TempDir& dir, const std::string& text,
                      const SweepOverrides& overrides = {}) {
  try {
    Load(dir, text, overrides);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "(no error)";
}

// A grid of `keys` config keys with `values` values each.
std::string Grid(int keys, int values) {
  const char* names[] = {"sim.K",     "uav.count",       "sensing.count",
                         "data.seed", "high.train.seed", "low.train.seed"};
  std::string text = "grid:\n";
  for (int k = 0; k < keys; ++k) {
    text += std::string("  ") + names[k] + ": [";
    for (int v = 1; v <= values; ++v) text += (v > 1 ? ", " : "") + std::to_string(v);
    text += "]\n";
  }
  return text;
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

// The start of a spec that trains: a velocity controller (a low.yaml in `dir`), a city, a
// train-high and an eval stage, on lines 1 to 5.
std::string TrainingStages(const testing::TempDir& dir) {
  testing::WriteText(dir.File("low.yaml"), "hidden: 32\n");
  return "low: " + dir.path() +
         "\nstages:\n  city: {preset: shanghai}\n  train-high: {}\n  eval: {baseline: SFG}\n";
}

// train_seeds: each cell trains once per seed; it needs a train-high stage and does not mix with
// a grid over the seed (docs/running.md §10.1).
TEST(SweepSpec, TrainSeedsAreDistinctAndNeedATrainHighStage) {
  testing::TempDir dir;
  const std::string stages = TrainingStages(dir);
  SweepSpec spec = Load(dir, stages + "train_seeds: [0, 2, 5]\ngrid:\n  sim.K: [3, 5]\n");
  EXPECT_THAT(spec.train_seeds, ElementsAre(0u, 2u, 5u));
  EXPECT_EQ(spec.points.size(), 2u);  // the seeds are within each cell, not more cells
  EXPECT_TRUE(Load(dir, stages).train_seeds.empty());
  std::string e = LoadError(dir, std::string(kStages) + "train_seeds: [0, 1]\n");
  EXPECT_THAT(e, HasSubstr("'train_seeds' needs a train-high stage"));
  e = LoadError(dir, stages + "train_seeds: [1, 1]\n");
  EXPECT_THAT(e, HasSubstr("'train_seeds' lists 1 twice"));
  e = LoadError(dir, stages + "train_seeds: [-1]\n");
  EXPECT_THAT(e, HasSubstr("train_seeds"));
  EXPECT_THAT(e, HasSubstr(dir.File("spec.yaml") + ":"));
  e = LoadError(dir, stages + "train_seeds: [0, 1]\ngrid:\n  high.train.seed: [3, 4]\n");
  EXPECT_THAT(e, HasSubstr("'train_seeds' and a grid key high.train.seed"));
  e = LoadError(dir, stages + "train_seeds: [0, 1]\ngrid:\n  train-high.seed: [3, 4]\n");
  EXPECT_THAT(e, HasSubstr("'train_seeds' and a grid key train-high.seed"));
  std::string with_flag = stages;
  with_flag.replace(with_flag.find("train-high: {}"), 14, "train-high: {seed: 3}");
  e = LoadError(dir, with_flag + "train_seeds: [0, 1]\n");
  EXPECT_THAT(e, HasSubstr("the train-high flag 'seed'"));
}

// `train_seeds: 3` reads as three runs; taken as a list of one it trained one run, of seed 3.
TEST(SweepSpec, TrainSeedsIsAListNotACount) {
  testing::TempDir dir;
  EXPECT_THAT(LoadError(dir, TrainingStages(dir) + "train_seeds: 3\n"),
              HasSubstr(dir.File("spec.yaml") + ":6: 'train_seeds: 3' is one value, not a list "
                                                "of seeds: write the seeds as a list, e.g. "
                                                "'train_seeds: [0, 1, 2]'"));
  // Episode seeds alike: `seeds: 3` would be the one seed 3.
  EXPECT_THAT(LoadError(dir, TrainingStages(dir) + "seeds: 3\n"),
              HasSubstr(dir.File("spec.yaml") + ":6: 'seeds: 3' is one value, not a list of "
                                                "seeds: write the seeds as a list, e.g. 'seeds: "
                                                "[0, 1, 2]' for three episode seeds"));
}

// --max-cells counts every training run: with train_seeds each one is a process and an array
// task of its own, so 2 cells x 2000 seeds are 4000 of them.
TEST(SweepSpec, MaxCellsCountsEachCellOncePerTrainingSeed) {
  testing::TempDir dir;
  std::string stages = TrainingStages(dir) + "train_seeds: [";
  for (int s = 0; s < 2000; ++s) stages += (s > 0 ? ", " : "") + std::to_string(s);
  stages += "]\n";
  EXPECT_THAT(LoadError(dir, stages + "grid:\n  sim.K: [3, 5]\n"),
              HasSubstr("the spec has 4000 training runs (2 cells x 2000 train_seeds), more than "
                        "--max-cells 1000 allows"));
  EXPECT_THAT(LoadError(dir, stages + "points:\n  - {sim.K: 3}\n  - {sim.K: 5}\n"),
              HasSubstr("the spec has 4000 training runs (2 points x 2000 train_seeds)"));
  EXPECT_THAT(LoadError(dir, stages), HasSubstr("the spec has 2000 training runs (1 cell x 2000 "
                                                "train_seeds)"));
  SweepOverrides large;
  large.max_cells = 4000;
  EXPECT_EQ(Load(dir, stages + "grid:\n  sim.K: [3, 5]\n", large).points.size(), 2u);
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

TEST(SweepSpec, ChecksEveryStageFlagAsItsSubcommandWould) {
  testing::TempDir dir;
  const std::string file = dir.File("spec.yaml");
  testing::WriteText(dir.File("low.yaml"), "hidden: 32\n");
  const std::string head = "low: " + dir.path() + "\nstages:\n  city: {}\n";
  std::string e = LoadError(dir, head + "  eval: {baselin: SFG}\n");
  EXPECT_THAT(e, HasSubstr(file + ":4: stage 'eval' has no flag 'baselin'"));
  EXPECT_THAT(e, HasSubstr("did you mean 'baseline'?"));
  const std::vector<std::pair<std::string, std::string>> values = {
      {"eval: {baseline: [SFG, SFGG]}", ":4: eval --baseline: unknown method 'SFGG'"},
      {"eval: {baseline: SFG, uavs: abc}", ":4: eval --uavs: 'abc'"},
      {"eval: {baseline: SFG, uavs: [20, 0]}", ":4: eval --uavs: '0'"},
      {"eval: {speed: fastest}", ":4: eval --speed: 'fastest' is not a registered speed"},
      {"eval: {split: tset}", ":4: eval --split: unknown split 'tset'"},
      {"eval: {sample: maybe}", ":4: eval --sample is an on/off flag"},
      {"eval: {days: true}", ":4: eval --days needs a value"},
      {"tune-speed: {dispatcher: nope}\n  eval: {}",
       ":4: tune-speed --dispatcher: 'nope' is not a registered"},
  };
  for (const auto& [stage, message] : values)
    EXPECT_THAT(LoadError(dir, head + "  " + stage + "\n"), HasSubstr(file + message));
  // A grid key that varies a flag: the flag and each of its values, at the key's line.
  e = LoadError(dir, head + "  train-high: {}\ngrid:\n  train-high.method: [tsrl, decoo]\n");
  EXPECT_THAT(e, HasSubstr(file + ":6: train-high --method: unknown learned method 'decoo' (one "
                                  "of tsrl, wo-sd, wo-sr, deco"));
  e = LoadError(dir, head + "  train-high: {}\ngrid:\n  train-high.methd: [tsrl]\n");
  EXPECT_THAT(e, HasSubstr(file + ":6: stage 'train-high' has no flag 'methd'"));
  EXPECT_THAT(e, HasSubstr("did you mean 'method'?"));
  e = LoadError(dir, head + "  eval: {}\npoints:\n  - {eval.uavs: 20}\n  - {eval.uavs: x}\n");
  EXPECT_THAT(e, HasSubstr(file + ":7: eval --uavs: 'x'"));

  // What passes: a list value becomes a comma-separated flag in the grid too, an empty one
  // leaves the flag out, and `false` leaves a switch out.
  const SweepSpec spec =
      Load(dir, head + "  eval: {sample: false}\ngrid:\n  eval.baseline: [[SFG, DFG], \"\"]\n");
  EXPECT_THAT(spec.points[0], ElementsAre(Pair("eval.baseline", "SFG,DFG")));
  EXPECT_THAT(StageFlags(*spec.Find(StageKind::kEval), spec.points[1]),
              ElementsAre(Pair("sample", "false")));
}

TEST(SweepSpec, RefusesAKeyGivenTwiceNamingItsLines) {
  testing::TempDir dir;
  const std::string file = dir.File("spec.yaml");
  std::string e = LoadError(dir, std::string(kStages) + "grid:\n  sim.K: [3, 5]\n  sim.K: [7]\n");
  EXPECT_THAT(e, HasSubstr(file + ":6: grid key 'sim.K' is given twice (first on line 5)"));
  e = LoadError(dir, std::string(kStages) + "  eval: {}\n");
  EXPECT_THAT(e, HasSubstr(file + ":4: stage 'eval' is given twice (first on line 3)"));
  e = LoadError(dir, std::string(kStages) + "seeds: [0]\nseeds: [1]\n");
  EXPECT_THAT(e, HasSubstr("field 'seeds' is given twice"));
  e = LoadError(dir, std::string(kStages) + "points:\n  - {sim.K: 3, sim.K: 4}\n");
  EXPECT_THAT(e, HasSubstr("point key 'sim.K' is given twice"));
  e = LoadError(dir, "stages:\n  city: {}\n  eval: {baseline: SFG, baseline: DFG}\n");
  EXPECT_THAT(e, HasSubstr("stage 'eval': flag 'baseline' is given twice"));
}

TEST(SweepSpec, RefusesMoreCellsThanTheCapBeforeMakingThem) {
  testing::TempDir dir;
  const std::string file = dir.File("spec.yaml");
  std::string e = LoadError(dir, std::string(kStages) + Grid(6, 10));
  EXPECT_THAT(e, HasSubstr(file + ":5: the spec has 1000000 cells (10 x 10 x 10 x 10 x 10 x 10), "
                                  "more than --max-cells 1000 allows"));
  SweepOverrides small;
  small.max_cells = 8;
  e = LoadError(dir, std::string(kStages) + Grid(2, 3), small);
  EXPECT_THAT(e, HasSubstr("the spec has 9 cells (3 x 3), more than --max-cells 8"));
  std::string points = "points:\n";
  for (int i = 0; i < 9; ++i) points += "  - {sim.K: " + std::to_string(i + 1) + "}\n";
  e = LoadError(dir, std::string(kStages) + points, small);
  EXPECT_THAT(e, HasSubstr("the spec has 9 points, more than --max-cells 8"));
  small.max_cells = 9;
  EXPECT_EQ(Load(dir, std::string(kStages) + Grid(2, 3), small).points.size(), 9u);
}

TEST(SweepSpec, ReadingALargeGridStopsAtAnInterrupt) {
  testing::TempDir dir;
  SweepOverrides large;
  large.max_cells = 100000;
  SetInterruptForTesting(SIGINT);
  EXPECT_THROW(Load(dir, std::string(kStages) + Grid(5, 10), large), Interrupted);
  SetInterruptForTesting(0);
}

}  // namespace
}  // namespace tsrl
