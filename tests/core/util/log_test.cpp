#include "core/util/log.h"

#include <gtest/gtest.h>

#include <string>

#include "support/test_support.h"

namespace tsrl {
namespace {

// A run killed without a chance to clean up (SIGKILL, the OOM killer) keeps what its log.txt
// had on disk. Reading the file while the FileLog is still open is what such a run leaves.
TEST(FileLog, AnInfoLineIsOnDiskWhileTheRunIsStillGoing) {
  testing::TempDir tmp;
  const std::string path = tmp.File("log.txt");
  log::FileLog file(path, /*append=*/false);
  log::Debug("reading the city");
  log::WriteFileOnly(log::Level::kInfo, "train-high  47% 56787/120000 decisions");
  const std::string on_disk = testing::ReadText(path);
  EXPECT_NE(on_disk.find("reading the city"), std::string::npos) << on_disk;
  EXPECT_NE(on_disk.find("47% 56787/120000 decisions"), std::string::npos) << on_disk;
}

TEST(FileLog, LinesLoggedBeforeTheFolderOpenedComeFirstAndAResumeAppends) {
  testing::TempDir tmp;
  const std::string path = tmp.File("log.txt");
  {
    log::FileLog first(path, /*append=*/false);
    log::Info("first invocation");
  }
  log::Info("before the folder opened");
  {
    log::FileLog resumed(path, /*append=*/true);
    log::Info("resumed invocation");
  }
  const std::string text = testing::ReadText(path);
  const size_t first = text.find("first invocation");
  const size_t before = text.find("before the folder opened");
  const size_t resumed = text.find("resumed invocation");
  ASSERT_NE(first, std::string::npos) << text;
  ASSERT_NE(before, std::string::npos) << text;
  ASSERT_NE(resumed, std::string::npos) << text;
  EXPECT_LT(first, before);
  EXPECT_LT(before, resumed);
}

TEST(FileLog, AResumeAfterAKillStartsOnANewLine) {
  testing::TempDir tmp;
  const std::string path = tmp.File("log.txt");
  const std::string cut = "2026-12-25 01:20:39.331 info  trai";  // the kill came mid-line
  testing::WriteText(path, cut);
  {
    log::FileLog resumed(path, /*append=*/true);
    log::Info("resuming at step 64240");
  }
  const std::string text = testing::ReadText(path);
  ASSERT_EQ(text.rfind(cut + "\n", 0), 0u) << text;
  EXPECT_EQ(text.substr(cut.size() + 1, 2), "20") << "a timestamped line follows: " << text;
  EXPECT_NE(text.find("resuming at step 64240"), std::string::npos) << text;
}

}  // namespace
}  // namespace tsrl
