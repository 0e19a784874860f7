// A --config file (or a sweep spec) that is a device, a FIFO or huge ends the command at once
// with exit 2 naming it, instead of reading without end or waiting for a writer.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <csignal>
#include <string>
#include <vector>

#include "core/util/atomic_file.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;

// Runs tsrl, failing the test (and killing the process) if it has not exited within `seconds`.
testing::CommandResult RunTsrlWithin(double seconds, const std::vector<std::string>& args) {
  testing::BackgroundTsrl process(args);
  const bool exited = testing::WaitFor(seconds, [&] {
    siginfo_t info{};
    return waitid(P_PID, process.pid(), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
           info.si_pid == process.pid();
  });
  if (!exited) {
    ADD_FAILURE() << "tsrl still running after " << seconds << " s";
    process.Signal(SIGKILL);
  }
  return process.Wait();
}

TEST(ConfigFileLimits, DevZeroIsRefusedAtOnce) {
  auto r = RunTsrlWithin(10, {"config", "--config", "/dev/zero"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err,
              HasSubstr("config file '/dev/zero' is a character device, not a regular file"));
}

TEST(ConfigFileLimits, AFifoIsRefusedWithoutWaitingForAWriter) {
  testing::TempDir tmp;
  ASSERT_EQ(mkfifo(tmp.File("cfg.yaml").c_str(), 0600), 0);
  auto r = RunTsrlWithin(10, {"config", "--config", tmp.File("cfg.yaml")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("config file '" + tmp.File("cfg.yaml") + "' is a FIFO"));
}

TEST(ConfigFileLimits, AFileOverTheLimitNamesItsSizeAndTheLimit) {
  testing::TempDir tmp;
  testing::WriteText(tmp.File("big.yaml"), std::string(kMaxConfigFileBytes + 1, '#'));
  auto r = RunTsrlWithin(10, {"config", "--config", tmp.File("big.yaml")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("config file '" + tmp.File("big.yaml") + "' is 4194305 bytes, " +
                               "more than the limit of 4194304 bytes"));
}

TEST(ConfigFileLimits, ASweepSpecThatIsADeviceOrAFifoIsRefusedAtOnce) {
  testing::TempDir tmp;
  auto r = RunTsrlWithin(10, {"sweep", "--spec", "/dev/zero", "--out", tmp.File("sweep")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("sweep spec '/dev/zero' is a character device"));
  ASSERT_EQ(mkfifo(tmp.File("spec.yaml").c_str(), 0600), 0);
  r = RunTsrlWithin(10, {"sweep", "--spec", tmp.File("spec.yaml"), "--out", tmp.File("sweep")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("sweep spec '" + tmp.File("spec.yaml") + "' is a FIFO"));
}

}  // namespace
}  // namespace tsrl
