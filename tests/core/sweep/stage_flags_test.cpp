// The stage flags a sweep spec may give are the subcommands' own: the table the spec is checked
// against (core/sweep/stage_flags.h) must list every option of each subcommand's --help but
// those the sweep wires itself, and nothing else.

#include "core/sweep/stage_flags.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>
#include <sstream>

#include "core/util/strings.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

// The long options a subcommand's --help lists (its first column), without --help.
std::set<std::string> HelpOptions(const std::string& help) {
  std::set<std::string> options;
  std::istringstream lines(help);
  std::string line, first;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    if (line.rfind("  -", 0) != 0 || !(words >> first)) continue;
    for (const auto& name : Split(first, ','))
      if (name.rfind("--", 0) == 0 && name != "--help") options.insert(name.substr(2));
  }
  return options;
}

// Set by the sweep on every stage (docs/running.md §10.1).
const std::set<std::string> kWired = {"out",       "data",  "low",      "model",   "tuned",
                                      "seeds",     "set",   "config",   "threads", "resume",
                                      "log-level", "trace", "synthetic"};

TEST(StageFlags, AreTheOptionsOfEachSubcommandsHelpButTheWiredOnes) {
  for (StageKind kind :
       {StageKind::kTuneSpeed, StageKind::kTrainLow, StageKind::kTrainHigh, StageKind::kEval}) {
    const auto help = testing::RunTsrl({StageName(kind), "--help"});
    if (help.exit_code != 0 && kind != StageKind::kEval && kind != StageKind::kTuneSpeed)
      continue;  // a build without libtorch has no training subcommands
    ASSERT_EQ(help.exit_code, 0) << help.err;
    std::set<std::string> expected;
    for (const auto& option : HelpOptions(help.out))
      if (!kWired.count(option)) expected.insert(option);
    const std::vector<std::string> names = StageFlagNames(kind);
    EXPECT_EQ(std::set<std::string>(names.begin(), names.end()), expected) << StageName(kind);
    EXPECT_EQ(names.size(), expected.size()) << StageName(kind) << ": a flag listed twice";
  }
}

TEST(StageFlags, SwitchesAreTheFlagsWithoutAValue) {
  EXPECT_TRUE(IsSwitchFlag(StageKind::kEval, "sample"));
  EXPECT_TRUE(IsSwitchFlag(StageKind::kTrainHigh, "allow-incomplete"));
  EXPECT_TRUE(IsSwitchFlag(StageKind::kTuneSpeed, "quiet"));
  EXPECT_FALSE(IsSwitchFlag(StageKind::kEval, "baseline"));
  EXPECT_FALSE(IsSwitchFlag(StageKind::kEval, "nonsense"));
}

}  // namespace
}  // namespace tsrl
