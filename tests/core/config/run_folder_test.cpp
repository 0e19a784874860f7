// Who may write a run folder (core/config/run_folder.h): a new or empty folder, or a run of the
// same command; never another command's folder or a folder of the user's own files.

#include "core/config/run_folder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;
using testing::RunTsrl;

void WriteManifestOf(const std::string& dir, const std::string& command,
                     const std::string& prefix = "") {
  EnsureDirectory(dir);
  testing::WriteText(JoinPath(dir, prefix + "manifest.yaml"),
                     "command: " + command + "\nstatus: complete\n");
}

TEST(RequireOwnFolder, ANewAnEmptyOrTheSameCommandsFolderPasses) {
  testing::TempDir root;
  EXPECT_NO_THROW(RequireOwnFolder(root.File("new"), "eval"));
  EnsureDirectory(root.File("empty"));
  testing::WriteText(root.File("empty/.lock"), "");  // tsrl's own housekeeping does not count
  EnsureDirectory(root.File("empty/last-failed-run"));
  EXPECT_NO_THROW(RequireOwnFolder(root.File("empty"), "eval"));
  WriteManifestOf(root.File("eval"), "eval");
  testing::WriteText(root.File("eval/results.csv"), "x\n");
  EXPECT_NO_THROW(RequireOwnFolder(root.File("eval"), "eval"));
}

TEST(RequireOwnFolder, AnotherCommandsFolderOrAUsersFolderIsRefused) {
  testing::TempDir root;
  WriteManifestOf(root.File("city"), "preprocess");
  try {
    RequireOwnFolder(root.File("city"), "eval");
    FAIL() << "an eval into a city folder";
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("holds the output of `tsrl preprocess`"));
  }
  EnsureDirectory(root.File("mine"));
  testing::WriteText(root.File("mine/notes.txt"), "my notes");
  try {
    RequireOwnFolder(root.File("mine"), "replay");
    FAIL() << "a replay into a user's folder";
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("is not empty and holds no tsrl replay run"));
  }
}

// A user's own .staging/ or last-failed-run/ (without a tsrl manifest) is not tsrl's
// housekeeping: the folder is refused rather than cleaned.
TEST(RequireOwnFolder, AUsersFolderNamedLikeTsrlsHousekeepingIsTheUsers) {
  testing::TempDir root;
  EnsureDirectory(root.File("mine/.staging"));
  testing::WriteText(root.File("mine/.staging/notes.txt"), "mine");
  EXPECT_THROW(RequireOwnFolder(root.File("mine"), "eval"), UsageError);
  EnsureDirectory(root.File("theirs/last-failed-run"));
  testing::WriteText(root.File("theirs/last-failed-run/manifest.yaml"), "command: eval\n");
  EXPECT_NO_THROW(RequireOwnFolder(root.File("theirs"), "eval"));
  EnsureDirectory(root.File("hidden"));
  testing::WriteText(root.File("hidden/.keep"), "");
  EXPECT_THROW(RequireOwnFolder(root.File("hidden"), "eval"), UsageError);
}

TEST(RequireOwnFolder, APrefixedRunJoinsOnlyTheCommandsItNames) {
  testing::TempDir root;
  RunFolderOptions weather = RunFolderOptions::Staged("weather_", {"preprocess"});
  WriteManifestOf(root.File("city"), "preprocess");
  EXPECT_NO_THROW(RequireOwnFolder(root.File("city"), "fetch-weather", weather));
  WriteManifestOf(root.File("city"), "fetch-weather", "weather_");
  EXPECT_NO_THROW(RequireOwnFolder(root.File("city"), "fetch-weather", weather));
  WriteManifestOf(root.File("model"), "train-high");
  EXPECT_THROW(RequireOwnFolder(root.File("model"), "fetch-weather", weather), UsageError);
}

// End to end: --out onto a city folder or a user's folder exits 2 and leaves every file as it
// was (the provenance too).
TEST(RunFolderCli, OutOntoAnotherCommandsOrAUsersFolderIsRefusedAndChangesNothing) {
  testing::TempDir city, mine, trace, eval;
  testing::MakeSyntheticCity(city.path(), 3, "hangzhou", {"data.orders_per_day=60"});
  const std::string manifest = testing::ReadText(city.File("manifest.yaml"));
  const std::string config = testing::ReadText(city.File("config.yaml"));
  auto into_city = RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG", "--uavs", "3",
                            "--split", "val", "--out", city.path()});
  EXPECT_EQ(into_city.exit_code, 2);
  EXPECT_THAT(into_city.err, HasSubstr("holds the output of `tsrl preprocess`"));
  EXPECT_EQ(testing::ReadText(city.File("manifest.yaml")), manifest);
  EXPECT_EQ(testing::ReadText(city.File("config.yaml")), config);
  EXPECT_FALSE(FileExists(city.File("results.csv")));

  ASSERT_EQ(RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG", "--uavs", "3", "--split",
                     "val", "--days", "1", "--trace", trace.path(), "--out", eval.path()})
                .exit_code,
            0);
  testing::WriteText(mine.File("index.html"), "my page");
  EnsureDirectory(mine.File("assets"));
  testing::WriteText(mine.File("assets/keep.txt"), "mine");
  auto into_mine = RunTsrl({"replay", "--trace", trace.path(), "--out", mine.path()});
  EXPECT_EQ(into_mine.exit_code, 2) << into_mine.err;
  EXPECT_THAT(into_mine.err, HasSubstr("is not empty and holds no tsrl replay run"));
  EXPECT_EQ(testing::ReadText(mine.File("index.html")), "my page");
  EXPECT_EQ(testing::ReadText(mine.File("assets/keep.txt")), "mine");
  EXPECT_FALSE(FileExists(mine.File("manifest.yaml")));
  EXPECT_FALSE(FileExists(mine.File(".lock")));
  // A --trace folder of a user's files is refused too; one of earlier traces is not.
  testing::TempDir eval2;
  auto trace_mine =
      RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG", "--uavs", "3", "--split", "val",
               "--days", "1", "--trace", mine.path(), "--out", eval2.path()});
  EXPECT_EQ(trace_mine.exit_code, 2);
  EXPECT_THAT(trace_mine.err, HasSubstr("which is not a trace"));
  EXPECT_EQ(testing::ReadText(mine.File("index.html")), "my page");
  auto trace_again =
      RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG", "--uavs", "3", "--split", "val",
               "--days", "1", "--trace", trace.path(), "--out", eval2.path()});
  EXPECT_EQ(trace_again.exit_code, 0) << trace_again.err;
}

}  // namespace
}  // namespace tsrl
