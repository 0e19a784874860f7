#include "core/util/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <stdexcept>

#include "core/util/error.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

size_t FilesIn(const std::string& dir) {
  size_t n = 0;
  for (auto& e : std::filesystem::directory_iterator(dir)) (void)e, ++n;
  return n;
}

TEST(AtomicFile, ReplacesTheTargetOnlyOnCommit) {
  testing::TempDir tmp;
  std::string path = tmp.File("results.csv");
  WriteFileAtomically(path, "old\n");
  {
    AtomicFileWriter w(path);
    w.Write("new, half");
    EXPECT_EQ(testing::ReadText(path), "old\n");  // readers never see a partial file
    w.Write(" done\n");
    w.Commit();
  }
  EXPECT_EQ(testing::ReadText(path), "new, half done\n");
  EXPECT_EQ(FilesIn(tmp.path()), 1u);
}

TEST(AtomicFile, AnExceptionLeavesNeitherPartialOutputNorTempFiles) {
  testing::TempDir tmp;
  std::string path = tmp.File("summary.csv");
  try {
    AtomicFileWriter w(path);
    w.Write("partial");
    throw std::runtime_error("killed");
  } catch (const std::runtime_error&) {
  }
  EXPECT_FALSE(FileExists(path));
  EXPECT_EQ(FilesIn(tmp.path()), 0u);
}

TEST(AtomicFile, UnwritableFolderIsAnErrorNamingThePath) {
  try {
    WriteFileAtomically("/nonexistent-dir/x.csv", "x");
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.csv"), std::string::npos);
  }
}

std::string SmallReadError(const std::string& path, size_t max_bytes) {
  try {
    ReadSmallFile(path, max_bytes, "config file");
  } catch (const UsageError& e) {
    return e.what();
  }
  return "no UsageError";
}

TEST(ReadSmallFile, ReadsARegularFileUpToTheLimit) {
  testing::TempDir tmp;
  testing::WriteText(tmp.File("a.yaml"), "uav:\n  count: 3\n");
  EXPECT_EQ(ReadSmallFile(tmp.File("a.yaml"), 17, "config file"), "uav:\n  count: 3\n");
  testing::WriteText(tmp.File("empty.yaml"), "");
  EXPECT_EQ(ReadSmallFile(tmp.File("empty.yaml"), 17, "config file"), "");
}

TEST(ReadSmallFile, AFileOverTheLimitIsRefusedWithItsSize) {
  testing::TempDir tmp;
  testing::WriteText(tmp.File("big.yaml"), std::string(18, '#'));
  EXPECT_EQ(
      SmallReadError(tmp.File("big.yaml"), 17),
      "config file '" + tmp.File("big.yaml") + "' is 18 bytes, more than the limit of 17 bytes");
}

// /dev/zero never ends and a FIFO without a writer blocks a plain read: both are refused at
// once, before a byte is read.
TEST(ReadSmallFile, DevicesAndFifosAreRefusedWithoutBlocking) {
  EXPECT_EQ(SmallReadError("/dev/zero", kMaxConfigFileBytes),
            "config file '/dev/zero' is a character device, not a regular file");
  testing::TempDir tmp;
  ASSERT_EQ(mkfifo(tmp.File("fifo").c_str(), 0600), 0);
  EXPECT_EQ(SmallReadError(tmp.File("fifo"), kMaxConfigFileBytes),
            "config file '" + tmp.File("fifo") + "' is a FIFO, not a regular file");
}

TEST(ReadSmallFile, MissingFilesAndFoldersGiveReadFilesErrors) {
  testing::TempDir tmp;
  EXPECT_EQ(SmallReadError(tmp.File("none.yaml"), 10),
            "cannot read '" + tmp.File("none.yaml") + "': No such file or directory");
  EXPECT_EQ(SmallReadError(tmp.path(), 10), "'" + tmp.path() + "' is a directory, not a file");
}

TEST(AbsolutePath, TwoSpellingsOfOneFolderAreOne) {
  EXPECT_EQ(AbsolutePath("/tmp/a/b/"), "/tmp/a/b");
  EXPECT_EQ(AbsolutePath("/tmp/a/./c/../b"), "/tmp/a/b");
  EXPECT_EQ(AbsolutePath("/"), "/");
  EXPECT_EQ(AbsolutePath(""), "");
  EXPECT_EQ(AbsolutePath("x").front(), '/');
}

}  // namespace
}  // namespace tsrl
