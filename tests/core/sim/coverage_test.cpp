#include "core/sim/coverage.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/util/rng.h"

namespace tsrl {
namespace {

CoverageConfig Levels(std::array<int, 2> grid, double slot_min,
                      std::vector<std::array<int, 3>> levels, double alpha) {
  CoverageConfig c;
  c.grid = grid;
  c.slot_min = slot_min;
  c.levels = std::move(levels);
  c.alpha = alpha;
  return c;
}

const Bbox kBox{30.0, 31.0, 120.0, 121.0};

// With alpha = 1, phi = E.
TEST(Coverage, UniformOccupancyOfEveryLevelGivesLog2N1) {
  // 4 x 4 cells, 2 slots, levels (1,1,1) and (2,2,2): one sample per finest cell.
  CoverageGrid g(Levels({4, 4}, 60, {{1, 1, 1}, {2, 2, 2}}, 1.0), kBox, 120);
  for (int cell = 0; cell < 32; ++cell) g.Add(cell);
  EXPECT_NEAR(g.LevelEntropy(0), 5.0, 1e-12);  // log2 32
  EXPECT_NEAR(g.LevelEntropy(1), 2.0, 1e-12);  // log2 4
  EXPECT_NEAR(g.Phi(), std::log2(32.0), 1e-12);
}

// Ji et al.'s two-level example: 16 fine cells, 4 coarse, Q = 4 spread one per coarse cell:
// E_coarse = 2 (weight 2), E_fine = 2 (weight 1), E = (2*2 + 1*2) / 2 = 3.
TEST(Coverage, JisTwoLevelExampleGivesThree) {
  CoverageGrid g(Levels({4, 4}, 60, {{1, 1, 1}, {2, 2, 1}}, 1.0), kBox, 60);
  EXPECT_DOUBLE_EQ(g.LevelWeight(0), 1.0);
  EXPECT_DOUBLE_EQ(g.LevelWeight(1), 2.0);
  for (int cell : {0, 2, 8, 10}) g.Add(cell);  // one in each 2x2 block
  EXPECT_NEAR(g.Phi(), 3.0, 1e-12);
}

TEST(Coverage, NoSamplesIsZeroAndOneSampleIsHalf) {
  CoverageGrid g(Levels({20, 20}, 60, {{1, 1, 1}, {2, 2, 2}, {4, 4, 4}}, 0.5), kBox, 960);
  EXPECT_EQ(g.Phi(), 0);
  g.Add(7);
  // E = 0 with one sample; phi = 0.5 * log2(2).
  EXPECT_NEAR(g.Phi(), 0.5, 1e-12);
}

TEST(Coverage, IncrementalGainEqualsRecomputation) {
  CoverageGrid g(Levels({20, 20}, 60, {{1, 1, 1}, {2, 2, 2}, {4, 4, 4}}, 0.5), kBox, 960);
  Rng rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    g.Clear();
    std::vector<int> cells;
    for (int k = 0; k < 40; ++k) {
      // Mix new cells and repeats of old ones.
      int cell = (!cells.empty() && rng.Uniform() < 0.3)
                     ? cells[rng.UniformInt(cells.size())]
                     : static_cast<int>(rng.UniformInt(20 * 20 * 16));
      double before = g.PhiOfCells(cells);
      double gain = g.Gain(cell);
      cells.push_back(cell);
      g.Add(cell);
      double after = g.PhiOfCells(cells);
      ASSERT_NEAR(gain, after - before, 1e-9);
      ASSERT_NEAR(g.Phi(), after, 1e-9);
    }
  }
}

TEST(Coverage, CellsFollowLatitudeLongitudeAndTime) {
  CoverageGrid g(Levels({20, 20}, 60, {{1, 1, 1}}, 0.5), kBox, 960);
  EXPECT_EQ(g.Cell({120.0, 30.0}, 0), 0);
  EXPECT_EQ(g.Cell({120.06, 30.0}, 0), 1);      // next column east
  EXPECT_EQ(g.Cell({120.0, 30.06}, 0), 20);     // next row north
  EXPECT_EQ(g.Cell({120.0, 30.0}, 61), 400);    // next slot
  EXPECT_EQ(g.Cell({121.0, 31.0}, 960), 6399);  // edges clamp into the cube
}

TEST(Coverage, PhiMaxBoundsEverySampleSetOfThatSize) {
  CoverageGrid g(Levels({20, 20}, 60, {{1, 1, 1}, {2, 2, 2}, {4, 4, 4}}, 0.5), kBox, 960);
  // docs/model.md §10: with 20 well-spread samples phi is about 5.2.
  EXPECT_NEAR(g.PhiMax(20), 5.23, 0.01);
  Rng rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<int> cells;
    for (int k = 0; k < 20; ++k) cells.push_back(static_cast<int>(rng.UniformInt(6400)));
    EXPECT_LE(g.PhiOfCells(cells), g.PhiMax(20) + 1e-12);
  }
}

}  // namespace
}  // namespace tsrl
