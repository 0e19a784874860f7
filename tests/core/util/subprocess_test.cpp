// Child processes and locks as the sweep uses them: argv reaches the child untouched (no
// shell), output is captured or logged, and an interrupt is forwarded to the children and ends
// the wait at once, as it ends the wait for a lock.

#include "core/util/subprocess.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <thread>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/folder_lock.h"
#include "core/util/interrupt.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

TEST(ChildProcesses, PassArgumentsWithoutAShellAndCaptureOutput) {
  testing::TempDir dir;
  const std::string injected = "$(touch " + dir.File("pwned") + "); echo 'x\"y'";
  const ChildExit echo = RunCapturing({"printf", "%s|%s", injected, "two words"});
  EXPECT_EQ(echo.code, 0);
  EXPECT_EQ(echo.out, injected + "|two words");
  EXPECT_FALSE(FileExists(dir.File("pwned")));

  const ChildExit env = RunCapturing({"sh", "-c", "echo \"$TSRL_X\" >&2; exit 3"}, {"TSRL_X=a b"});
  EXPECT_EQ(env.code, 3);
  EXPECT_EQ(env.out, "");
  EXPECT_EQ(env.err, "a b\n");

  const std::string log = dir.File("child.log");
  EXPECT_EQ(RunProcess({"sh", "-c", "echo out; echo err >&2"}, log), 0);
  EXPECT_EQ(RunProcess({"sh", "-c", "echo more; kill -TERM $$"}, log), 128 + SIGTERM);
  EXPECT_EQ(testing::ReadText(log), "out\nerr\nmore\n");
  EXPECT_THROW(RunProcess({"no-such-program-tsrl"}, log), RuntimeError);
}

TEST(ChildProcesses, AnInterruptIsForwardedToEveryChildAndEndsTheWait) {
  testing::TempDir dir;
  ChildProcesses children;
  // Each child says which signal ended it.
  for (const char* name : {"a", "b"})
    children.Start({"sh", "-c",
                    "trap 'echo INT >" + dir.File(name) +
                        "; exit 130' INT; "
                        "while :; do sleep 0.05; done"});
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the traps are set
  SetInterruptForTesting(SIGINT);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THROW(children.WaitAny(), Interrupted);
  SetInterruptForTesting(0);
  EXPECT_LT(SecondsSince(start), 2.0);
  EXPECT_EQ(children.running(), 0u);
  EXPECT_EQ(testing::ReadText(dir.File("a")), "INT\n");
  EXPECT_EQ(testing::ReadText(dir.File("b")), "INT\n");
}

TEST(FolderLock, OneWriterAtATimeAndAnInterruptibleWait) {
  testing::TempDir dir;
  FolderLock writer(dir.path(), "eval");
  try {
    FolderLock second(dir.path(), "eval");
    ADD_FAILURE() << "a second writer got the lock";
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("is in use by another tsrl process (pid "));
  }
  const std::string shared = dir.File("stage.lock");
  FolderLock first = FolderLock::Await(shared, "sweep cell-0000 train-low");
  SetInterruptForTesting(SIGINT);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THROW(FolderLock::Await(shared, "sweep cell-0001 train-low"), Interrupted);
  SetInterruptForTesting(0);
  EXPECT_LT(SecondsSince(start), 1.0);
  first.Release();
  EXPECT_TRUE(FolderLock::Await(shared, "sweep cell-0001 train-low").held());
}

// A turn on a folder itself (cells making a new folder a sweep's): one holder at a time, the
// folder created if needed and left without a file of the lock's.
TEST(FolderLock, ATurnOnAFolderPutsNoFileInIt) {
  testing::TempDir dir;
  const std::string folder = dir.File("new sweep");
  FolderLock turn = FolderLock::AwaitDirectory(folder);
  EXPECT_TRUE(std::filesystem::is_empty(folder));
  SetInterruptForTesting(SIGTERM);
  EXPECT_THROW(FolderLock::AwaitDirectory(folder), Interrupted);  // it waited, then stopped
  SetInterruptForTesting(0);
  turn.Release();
  EXPECT_TRUE(FolderLock::AwaitDirectory(folder).held());
  EXPECT_TRUE(std::filesystem::is_empty(folder));
}

}  // namespace
}  // namespace tsrl
