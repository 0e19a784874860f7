#include "core/util/rng.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tsrl {
namespace {

TEST(Rng, SameSeedSameStreamDifferentSeedDifferentStream) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    uint64_t x = a.NextU64();
    EXPECT_EQ(x, b.NextU64());
    EXPECT_NE(x, c.NextU64());
  }
}

TEST(Rng, StateRoundTripContinuesTheStream) {
  Rng a(7);
  a.Normal();  // leaves a spare normal in the state
  Rng::State st = a.state();
  Rng b(0);
  b.set_state(st);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.Normal(), b.Normal());
}

TEST(Rng, DerivedSeedsDependOnEveryTag) {
  EXPECT_NE(DeriveSeed(1, {2, 3}), DeriveSeed(1, {3, 2}));
  EXPECT_NE(DeriveSeed(1, {2}), DeriveSeed(2, {2}));
  EXPECT_EQ(DeriveSeed(5, {6, 7}), DeriveSeed(5, {6, 7}));
}

// Moments over many draws, with tolerances of several standard errors.
TEST(Rng, DistributionsHaveTheirMoments) {
  Rng rng(1);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0, sw = 0, sp = 0, sp_small = 0;
  for (int i = 0; i < n; ++i) {
    su += rng.Uniform();
    double z = rng.Normal();
    sn += z;
    sn2 += z * z;
    sw += rng.Weibull(2.0, 1.0);
    sp += rng.Poisson(248.0);
    sp_small += rng.Poisson(3.5);
  }
  EXPECT_NEAR(su / n, 0.5, 0.003);
  EXPECT_NEAR(sn / n, 0.0, 0.01);
  EXPECT_NEAR(sn2 / n, 1.0, 0.01);
  EXPECT_NEAR(sw / n, std::tgamma(1.5), 0.005);
  EXPECT_NEAR(sp / n, 248.0, 0.2);
  EXPECT_NEAR(sp_small / n, 3.5, 0.02);
}

TEST(Rng, UniformIntCoversItsRangeOnly) {
  Rng rng(3);
  int counts[7] = {};
  for (int i = 0; i < 70000; ++i) {
    uint64_t k = rng.UniformInt(7);
    ASSERT_LT(k, 7u);
    ++counts[k];
  }
  for (int c : counts) EXPECT_NEAR(c, 10000, 400);
}

}  // namespace
}  // namespace tsrl
