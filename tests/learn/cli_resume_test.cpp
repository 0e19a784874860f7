// Training runs that are disturbed, through the `tsrl` binary on a tiny synthetic city: a full
// disk while saving a checkpoint, SIGINT, and `--resume`, which continues a run bit for bit.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>

#include "core/config/run_folder.h"
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using testing::RunTsrl;
using testing::RunTsrlWithEnv;

// curve.csv without its one timing column (samples per second), which no run reproduces.
std::string CurveWithoutTiming(const std::string& path) {
  std::string out;
  auto rows = testing::ReadCsvRows(path);
  size_t sps = 0;
  for (size_t k = 0; k < rows[0].size(); ++k)
    if (rows[0][k] == "sps") sps = k;
  for (const auto& row : rows) {
    for (size_t k = 0; k < row.size(); ++k)
      if (k != sps) out += row[k] + ",";
    out += "\n";
  }
  return out;
}

// A resumed run against one never interrupted: the same curve (but its timing column), the same
// validation table and the same models.
void ExpectSameRun(const testing::TempDir& resumed, const testing::TempDir& straight) {
  EXPECT_EQ(CurveWithoutTiming(resumed.File("curve.csv")),
            CurveWithoutTiming(straight.File("curve.csv")));
  EXPECT_EQ(testing::ReadText(resumed.File("val.csv")),
            testing::ReadText(straight.File("val.csv")));
  for (const char* model : {"policy.bin", "last_policy.bin"})
    EXPECT_EQ(testing::ReadText(resumed.File(model)), testing::ReadText(straight.File(model)))
        << model;
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

std::vector<std::string> LeftoverTemporaries(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp") != std::string::npos)
      names.push_back(e.path().filename().string());
  return names;
}

class CliResume : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    city_ = new testing::TempDir;
    testing::MakeSyntheticCity(
        city_->path(), 10, "shanghai",
        {"uav.count=3", "sensing.count=4", "episode.end=10:00", "data.orders_per_day=60"});
  }
  static void TearDownTestSuite() { delete city_; }
  static std::vector<std::string> TrainLow(const std::string& out, const std::string& steps) {
    return {"train-low",
            "--data",
            city_->path(),
            "--steps",
            steps,
            "--set",
            "low.hidden=32",
            "--set",
            "low.train.checkpoint_every=2",
            "--set",
            "low.train.eval_every=3",
            "--out",
            out};
  }
  static testing::TempDir* city_;
};
testing::TempDir* CliResume::city_ = nullptr;

TEST_F(CliResume, AnInterruptedTrainLowResumesBitForBit) {
  testing::TempDir straight, broken;
  auto a = RunTsrl(TrainLow(straight.path(), "4000"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  // Interrupted after update 5 (the checkpoint of update 4 is the last), then resumed.
  auto b = RunTsrlWithEnv({"TSRL_FAULT_INJECT=interrupt-after-update:5"},
                          TrainLow(broken.path(), "4000"));
  EXPECT_EQ(b.exit_code, 130) << b.err;
  EXPECT_THAT(b.err, HasSubstr("interrupted by SIGINT"));
  EXPECT_THAT(b.err, HasSubstr("resume with: "));
  EXPECT_THAT(b.err, HasSubstr("--resume"));
  EXPECT_EQ(RunStatus(broken.path()), "interrupted");
  std::vector<std::string> resume = TrainLow(broken.path(), "4000");
  resume.push_back("--resume");
  auto c = RunTsrl(resume);
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_THAT(c.err, HasSubstr("resuming at step"));
  EXPECT_EQ(RunStatus(broken.path()), "complete");
  ExpectSameRun(broken, straight);
  // Both command lines are in overrides.txt, and the log continues.
  EXPECT_THAT(testing::ReadText(broken.File("overrides.txt")), HasSubstr("--resume"));
  EXPECT_THAT(testing::ReadText(broken.File("log.txt")), HasSubstr("train-low resumes"));
}

TEST_F(CliResume, AnInterruptedTrainHighResumesBitForBit) {
  testing::TempDir low;
  ASSERT_EQ(RunTsrl(TrainLow(low.path(), "1500")).exit_code, 0);
  // TSRL, and DyPS, whose policy carries episode state (roles, trajectories) in the checkpoint.
  for (const std::string method : {"tsrl", "dyps"}) {
    SCOPED_TRACE(method);
    testing::TempDir straight, broken;
    auto high = [&](const std::string& out) {
      return std::vector<std::string>{"train-high",
                                      "--method",
                                      method,
                                      "--data",
                                      city_->path(),
                                      "--low",
                                      low.path(),
                                      "--steps",
                                      "600",
                                      "--set",
                                      "high.ppo.rollout=64",
                                      "--set",
                                      "high.train.checkpoint_every=2",
                                      "--set",
                                      "high.train.eval_every=3",
                                      "--set",
                                      "high.train.bc_decisions=300",
                                      "--set",
                                      "high.embed=32",
                                      "--set",
                                      "high.hidden=32",
                                      "--set",
                                      "high.head_hidden=32",
                                      "--out",
                                      out};
    };
    auto a = RunTsrl(high(straight.path()));
    ASSERT_EQ(a.exit_code, 0) << a.err;
    auto b = RunTsrlWithEnv({"TSRL_FAULT_INJECT=interrupt-after-update:3"}, high(broken.path()));
    ASSERT_EQ(b.exit_code, 130) << b.err;
    auto resume = high(broken.path());
    resume.push_back("--resume");
    auto c = RunTsrl(resume);
    ASSERT_EQ(c.exit_code, 0) << c.err;
    ExpectSameRun(broken, straight);

    // Interrupted before its first PPO update: the clone of SFG is kept, and the resumed run
    // neither clones again nor ends elsewhere.
    testing::TempDir early;
    auto d = RunTsrlWithEnv({"TSRL_FAULT_INJECT=interrupt-after-update:0"}, high(early.path()));
    ASSERT_EQ(d.exit_code, 130) << d.err;
    EXPECT_THAT(d.err, HasSubstr("the last checkpoint"));
    EXPECT_THAT(d.err, Not(HasSubstr("no checkpoint was written")));
    const size_t clones = Count(testing::ReadText(early.File("log.txt")), "cloned SFG");
    EXPECT_EQ(clones, 1u);
    auto early_resume = high(early.path());
    early_resume.push_back("--resume");
    auto e = RunTsrl(early_resume);
    ASSERT_EQ(e.exit_code, 0) << e.err;
    EXPECT_THAT(e.err, HasSubstr("resuming at step 0 (update 0)"));
    EXPECT_EQ(Count(testing::ReadText(early.File("log.txt")), "cloned SFG"), clones);
    ExpectSameRun(early, straight);
  }
}

TEST_F(CliResume, AFullDiskWhileSavingACheckpointFailsCleanly) {
  testing::TempDir run;
  ASSERT_EQ(RunTsrl(TrainLow(run.path(), "1000")).exit_code, 0);
  const std::string before = testing::ReadText(run.File("checkpoint.pt"));
  std::vector<std::string> more = TrainLow(run.path(), "3000");
  more.push_back("--resume");
  auto r = RunTsrlWithEnv({"TSRL_FAULT_INJECT=write-fail:checkpoint.pt"}, more);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("cannot write"));
  EXPECT_THAT(r.err, HasSubstr("checkpoint.pt"));
  EXPECT_THAT(r.err, HasSubstr("No space left on device"));
  EXPECT_TRUE(LeftoverTemporaries(run.path()).empty())
      << ::testing::PrintToString(LeftoverTemporaries(run.path()));
  EXPECT_EQ(testing::ReadText(run.File("checkpoint.pt")), before);
  EXPECT_EQ(RunStatus(run.path()), "failed");
}

TEST_F(CliResume, ARefusedResumeChangesNothingInTheFolder) {
  testing::TempDir run;
  ASSERT_EQ(RunTsrl(TrainLow(run.path(), "1000")).exit_code, 0);
  const std::string config = testing::ReadText(run.File("config.yaml"));
  const std::string manifest = testing::ReadText(run.File("manifest.yaml"));
  std::vector<std::string> changed = TrainLow(run.path(), "1000");
  changed.insert(changed.end(), {"--set", "low.hidden=64", "--resume"});
  auto r = RunTsrl(changed);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("the config differs from the checkpoint's run in low.hidden "
                               "(32 -> 64)"));
  EXPECT_EQ(testing::ReadText(run.File("config.yaml")), config);
  EXPECT_EQ(testing::ReadText(run.File("manifest.yaml")), manifest);
  // --resume where there is nothing to resume says it starts fresh.
  testing::TempDir fresh;
  std::vector<std::string> first = TrainLow(fresh.path(), "300");
  first.push_back("--resume");
  auto f = RunTsrl(first);
  ASSERT_EQ(f.exit_code, 0) << f.err;
  EXPECT_THAT(f.err, HasSubstr("no checkpoint in " + fresh.path() + ", starting fresh"));
}

// A train-high folder resumed with another --method or another Stage I controller: refused with
// exit 2 naming what differs, before anything in the folder changes, so its model stays usable.
TEST_F(CliResume, AResumeWithAnotherMethodOrControllerIsRefusedAndTheModelStaysIntact) {
  testing::TempDir low, other_low, run, eval;
  ASSERT_EQ(RunTsrl(TrainLow(low.path(), "600")).exit_code, 0);
  std::vector<std::string> other = TrainLow(other_low.path(), "600");
  other.insert(other.end(), {"--seed", "5"});  // other weights (the digest, not the path, counts)
  ASSERT_EQ(RunTsrl(other).exit_code, 0);
  auto high = [&](const std::string& method, const std::string& low_dir) {
    return std::vector<std::string>{"train-high",
                                    "--method",
                                    method,
                                    "--data",
                                    city_->path(),
                                    "--low",
                                    low_dir,
                                    "--steps",
                                    "128",
                                    "--set",
                                    "high.ppo.rollout=64",
                                    "--set",
                                    "high.train.bc_decisions=100",
                                    "--resume",
                                    "--out",
                                    run.path()};
  };
  ASSERT_EQ(RunTsrl(high("deco", low.path())).exit_code, 0);
  const std::string manifest = testing::ReadText(run.File("manifest.yaml"));
  const std::string config = testing::ReadText(run.File("config.yaml"));
  auto method = RunTsrl(high("tsrl", low.path()));
  EXPECT_EQ(method.exit_code, 2) << method.err;
  EXPECT_THAT(method.err, HasSubstr("was trained with another method (deco -> tsrl)"));
  EXPECT_THAT(method.err, Not(HasSubstr("Exception raised from")));  // no libtorch backtrace
  // w/o SR also changes a config key; the method is what the message names.
  auto sr = RunTsrl(high("wo-sr", low.path()));
  EXPECT_EQ(sr.exit_code, 2) << sr.err;
  EXPECT_THAT(sr.err, HasSubstr("was trained with another method (deco -> wo-sr)"));
  auto controller = RunTsrl(high("deco", other_low.path()));
  EXPECT_EQ(controller.exit_code, 2) << controller.err;
  EXPECT_THAT(controller.err, HasSubstr("was trained with another low ("));
  EXPECT_EQ(testing::ReadText(run.File("manifest.yaml")), manifest);
  EXPECT_EQ(testing::ReadText(run.File("config.yaml")), config);
  auto r = RunTsrl({"eval", "--data", city_->path(), "--model", run.path(), "--low", low.path(),
                    "--uavs", "3", "--out", eval.path()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

// Interrupted before its first checkpoint (while it clones SFG: the checkpoint of update 0
// follows the clone), a run says so rather than promising one.
TEST_F(CliResume, AnInterruptBeforeTheFirstCheckpointSaysThereIsNone) {
  testing::TempDir low, run;
  ASSERT_EQ(RunTsrl(TrainLow(low.path(), "1500")).exit_code, 0);
  testing::BackgroundTsrl training({"train-high", "--data", city_->path(), "--low", low.path(),
                                    "--steps", "600", "--set", "high.train.bc_decisions=100000000",
                                    "--set", "high.embed=32", "--set", "high.hidden=32", "--set",
                                    "high.head_hidden=32", "--out", run.path()});
  // The run folder is made (status running) just before the cloning starts.
  ASSERT_TRUE(testing::WaitFor(60, [&] { return RunStatus(run.path()) == "running"; }));
  training.Signal(SIGINT);
  auto r = training.Wait();
  EXPECT_EQ(r.exit_code, 130) << r.err;
  EXPECT_FALSE(FileExists(run.File("checkpoint.pt")));
  EXPECT_THAT(r.err, HasSubstr("no checkpoint was written to " + run.path()));
  EXPECT_THAT(r.err, Not(HasSubstr("is kept")));
}

TEST_F(CliResume, SigintDuringTrainingMarksTheRunInterrupted) {
  testing::TempDir run;
  testing::BackgroundTsrl training(TrainLow(run.path(), "100000000"));
  ASSERT_TRUE(testing::WaitFor(60, [&] { return FileExists(run.File("checkpoint.pt")); }));
  training.Signal(SIGINT);
  auto r = training.Wait();
  EXPECT_EQ(r.exit_code, 130) << r.err;
  EXPECT_THAT(r.err, HasSubstr("interrupted by SIGINT; the last checkpoint in " + run.path() +
                               " is kept; resume with: "));
  EXPECT_EQ(RunStatus(run.path()), "interrupted");
  EXPECT_TRUE(LeftoverTemporaries(run.path()).empty());
}

TEST_F(CliResume, TrainHighRefusesAnUnfinishedVelocityController) {
  testing::TempDir low, high;
  ASSERT_EQ(
      RunTsrlWithEnv({"TSRL_FAULT_INJECT=interrupt-after-update:2"}, TrainLow(low.path(), "3000"))
          .exit_code,
      130);
  auto r = RunTsrl({"train-high", "--data", city_->path(), "--low", low.path(), "--steps", "100",
                    "--set", "high.train.bc_decisions=300", "--out", high.path()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("(--low) holds a run that did not complete (status: interrupted)"));
  EXPECT_FALSE(FileExists(high.File("config.yaml")));
}

}  // namespace
}  // namespace tsrl
