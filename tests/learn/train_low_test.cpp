// train-low end to end on a small synthetic city: outputs, resume, refusal to overwrite.

#include "learn/train_low.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/infer/low_model.h"
#include "core/policy/registry.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/progress.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

class TrainLowSmall : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    city_ = new testing::TempDir;
    testing::MakeSyntheticCity(city_->path(), 6, "hangzhou");
  }
  static void TearDownTestSuite() { delete city_; }
  TrainLowOptions Options(const std::string& out, int64_t steps) {
    Progress::SetQuiet(true);
    TrainLowOptions o;
    o.data_dir = city_->path();
    o.out_dir = out;
    o.config =
        LoadConfigOver(city_->File("config.yaml"), {},
                       {"low.train.total_steps=" + std::to_string(steps), "low.train.eval_every=4",
                        "low.train.checkpoint_every=4", "low.train.num_envs=2", "low.hidden=64"});
    o.run.command = "train-low";
    return o;
  }
  static testing::TempDir* city_;
};
testing::TempDir* TrainLowSmall::city_ = nullptr;

TEST_F(TrainLowSmall, WritesAControllerEvalCanFlyAndResumesWhereItStopped) {
  testing::TempDir out;
  TrainingResult first = RunTrainLow(Options(out.path(), 3000));
  EXPECT_GE(first.steps, 3000);
  for (const char* f : {"policy.bin", "low.yaml", "curve.csv", "val.csv", "checkpoint.pt",
                        "config.yaml", "manifest.yaml", "overrides.txt"})
    EXPECT_TRUE(FileExists(out.File(f))) << f;
  auto curve = testing::ReadCsvRows(out.File("curve.csv"));
  EXPECT_EQ(curve[0],
            (std::vector<std::string>{
                "step",       "episode_return", "policy_loss",   "value_loss",    "entropy",
                "approx_kl",  "clipfrac",       "explained_var", "energy_per_km", "late_rate",
                "sps",        "grad_norm",      "adv_mean",      "adv_std",       "return_mean",
                "return_std", "value_mean",     "value_std",     "reward_std",    "lr",
                "ratio_dev0", "grad_cosine",    "epochs",        "critic_only",   "kl_anchor",
                "logp_dev"}));
  EXPECT_EQ(static_cast<int>(curve.size()) - 1, first.updates);

  // The exported controller is what `eval --speed learned` flies.
  ComponentContext ctx;
  Config config = LoadConfig({}, {});
  ctx.config = &config;
  ctx.low_dir = out.path();
  auto speed = MakeSpeedController("learned", ctx);
  // It started at the best constant airspeed on validation and plans at it (low.train.init).
  auto start = testing::ReadCsvRows(out.File("init_speed.csv"));
  ASSERT_EQ(start.size(), 1u + 5);
  std::string chosen;
  for (const auto& row : start)
    if (row.back() == "1") chosen = row[0];
  EXPECT_DOUBLE_EQ(speed->planning_fraction(), std::stod(chosen));
  // Validation starts with the starting policy, the first candidate of model selection.
  auto val = testing::ReadCsvRows(out.File("val.csv"));
  EXPECT_EQ(val[0],
            (std::vector<std::string>{"update", "step", "profit", "delta_vs_best", "delta_ci_low",
                                      "delta_ci_high", "energy_kwh", "orders_on_time",
                                      "orders_done", "forced_returns", "delta_vs_start",
                                      "start_ci_low", "start_ci_high", "best"}));
  EXPECT_EQ(val[1][0], "0");
  EXPECT_EQ(val[1].back(), "1");
  EXPECT_EQ(std::stod(val[1][10]), 0.0);  // the start against itself

  // Without --resume an existing checkpoint is never overwritten.
  EXPECT_THROW(RunTrainLow(Options(out.path(), 6000)), UsageError);
  // --resume continues the step counter and the curve.
  TrainLowOptions resume = Options(out.path(), 6000);
  resume.resume = true;
  TrainingResult second = RunTrainLow(resume);
  EXPECT_GE(second.steps, 6000);
  EXPECT_GT(second.updates, first.updates);
  auto resumed = testing::ReadCsvRows(out.File("curve.csv"));
  ASSERT_EQ(static_cast<int>(resumed.size()) - 1, second.updates);
  EXPECT_EQ(resumed[first.updates][0], curve[first.updates][0]);  // the old rows are kept
  EXPECT_GT(std::stoll(resumed[first.updates + 1][0]), std::stoll(curve.back()[0]));
}

TEST_F(TrainLowSmall, IsDeterministicForASeed) {
  testing::TempDir a, b;
  RunTrainLow(Options(a.path(), 1500));
  RunTrainLow(Options(b.path(), 1500));
  auto ca = testing::ReadCsvRows(a.File("curve.csv")),
       cb = testing::ReadCsvRows(b.File("curve.csv"));
  ASSERT_EQ(ca.size(), cb.size());
  for (size_t r = 1; r < ca.size(); ++r)
    for (size_t c = 0; c < ca[0].size(); ++c) {
      if (ca[0][c] == "sps") continue;  // the only column that measures the machine
      EXPECT_EQ(ca[r][c], cb[r][c]) << "row " << r << " column " << ca[0][c];
    }
  EXPECT_EQ(testing::ReadText(a.File("policy.bin")), testing::ReadText(b.File("policy.bin")));
}

}  // namespace
}  // namespace tsrl
