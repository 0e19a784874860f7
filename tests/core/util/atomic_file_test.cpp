#include "core/util/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>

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

}  // namespace
}  // namespace tsrl
