#include "core/util/progress.h"

#include <gtest/gtest.h>

namespace tsrl {
namespace {

TEST(Progress, TimeLeftCountsTheRateOfThisRunOnly) {
  // 60 of 100 done after 30 s from a fresh start: 2 per second, 40 left -> 20 s.
  EXPECT_DOUBLE_EQ(SecondsLeft(30, 60, 100, 0), 20);
  // Resumed at 50: 10 done in 10 s is 1 per second, 40 left -> 40 s (not 10 s × 40/60).
  EXPECT_DOUBLE_EQ(SecondsLeft(10, 60, 100, 50), 40);
}

TEST(Progress, NoTimeLeftBeforeAnyWorkOrAfterTheEnd) {
  EXPECT_LT(SecondsLeft(5, 0, 100, 0), 0);
  EXPECT_LT(SecondsLeft(5, 50, 100, 50), 0);  // resumed, nothing new yet
  EXPECT_LT(SecondsLeft(5, 100, 100, 0), 0);
}

}  // namespace
}  // namespace tsrl
