#include "core/util/strings.h"

#include <gtest/gtest.h>

namespace tsrl {
namespace {

TEST(ParseDouble, AcceptsOnlyWholeNumbers) {
  EXPECT_EQ(ParseDouble(" 120.5 "), 120.5);
  EXPECT_EQ(ParseDouble("+3"), 3.0);
  EXPECT_FALSE(ParseDouble(""));
  EXPECT_FALSE(ParseDouble("nan"));
  EXPECT_FALSE(ParseDouble("12abc"));
  EXPECT_FALSE(ParseDouble("inf"));
}

TEST(FormatDouble, RoundTripsShortest) {
  EXPECT_EQ(FormatDouble(0.04), "0.04");
  EXPECT_EQ(FormatDouble(-0.0), "0");
  EXPECT_EQ(FormatDouble(1e-5), "1e-05");
  double v = 0.1 + 0.2;
  EXPECT_EQ(*ParseDouble(FormatDouble(v)), v);
}

TEST(EditDistance, CountsEdits) {
  EXPECT_EQ(EditDistance("energy.k3", "energy.k1"), 1);
  EXPECT_EQ(EditDistance("", "abc"), 3);
}

TEST(ShellQuote, QuotesOnlyWhenNeeded) {
  EXPECT_EQ(ShellQuote("--set"), "--set");
  EXPECT_EQ(ShellQuote("a b"), "'a b'");
  EXPECT_EQ(ShellQuote("it's"), "'it'\\''s'");
}

}  // namespace
}  // namespace tsrl
