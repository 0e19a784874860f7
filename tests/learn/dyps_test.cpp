// DyPS beyond the generic conformance test: the LSTM block against libtorch and by hand, the
// role decisions (one per UAV per role period, scored by the learner as the policy scores them)
// and the reward-prediction loss that trains the trajectory encoder.

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "core/infer/dyps_model.h"
#include "core/infer/lstm.h"
#include "core/infer/weights.h"
#include "core/policy/learned_methods.h"
#include "core/policy/model_card.h"
#include "learn/dispatch_fixtures.h"
#include "learn/dispatch_learner.h"
#include "learn/dyps_net.h"
#include "learn/flat_adam.h"
#include "learn/lstm.h"

namespace tsrl {
namespace {

double Sigmoid(double x) { return 1 / (1 + std::exp(-x)); }

TEST(Lstm, OneUnitByHand) {
  // I = H = 1, gates i f g o: W_ih = (0.5, -1, 2, 1), W_hh = (1, 0, -0.5, 0.5), biases 0.1.
  WeightFile w;
  w.Put("l.ih.0.weight", {4, 1}, {0.5f, -1.f, 2.f, 1.f});
  w.Put("l.ih.0.bias", {4}, {0.1f, 0.1f, 0.1f, 0.1f});
  w.Put("l.hh.0.weight", {4, 1}, {1.f, 0.f, -0.5f, 0.5f});
  w.Put("l.hh.0.bias", {4}, {0.f, 0.f, 0.f, 0.f});
  Lstm lstm = Lstm::FromWeights(w, "l");
  const float x[2] = {1.f, -2.f};
  double h = 0, c = 0;
  for (float xt : x) {
    const double i = Sigmoid(0.5 * xt + 0.1 + 1 * h), f = Sigmoid(-1 * xt + 0.1);
    const double g = std::tanh(2 * xt + 0.1 - 0.5 * h), o = Sigmoid(1 * xt + 0.1 + 0.5 * h);
    c = f * c + i * g;
    h = o * std::tanh(c);
  }
  float out = 0;
  lstm.Run(x, 2, &out);
  EXPECT_NEAR(out, h, 1e-6);
  lstm.Run(x, 0, &out);
  EXPECT_EQ(out, 0.f) << "no steps: the zero state";
}

TEST(Lstm, TheTorchFreeLayerEqualsLibtorch) {
  torch::manual_seed(3);
  LstmNet net(7, 5);
  WeightFile w;
  net->Export(&w, "lstm");
  Lstm lstm = Lstm::FromWeights(w, "lstm");
  auto x = torch::randn({1, 9, 7});
  torch::NoGradGuard g;
  auto expected = net->forward(x).select(1, -1).squeeze(0);
  float out[5];
  lstm.Run(x.contiguous().data_ptr<float>(), 9, out);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(out[k], expected[k].item<float>(), 1e-5);
}

class Dyps : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::manual_seed(11);
    // Five-minute macro steps (K = 1): twelve of them make a role period.
    learner_ = MakeDypsLearner(LoadConfig({}, {"sim.K=1"}));
    ASSERT_EQ(learner_->Architecture().at("period_steps"), kSteps);
    torch::NoGradGuard g;
    for (auto& p : learner_->module().parameters()) p.add_(torch::randn_like(p) * 0.2);
    WeightFile w;
    learner_->ExportWeights(&w);
    ExportNormalizers(norms_.u, norms_.z, norms_.g, &w);
    policy_ = std::make_unique<DypsModel>(DypsModel::FromWeights(w, kSteps));
    policy_->Reset(5);
  }
  // Plays every decision of a macro step at `time_min` (one per valid UAV; the observation is
  // not changed by them) and returns their inner decisions.
  std::vector<InnerDecision> StepAt(DispatchObservation obs, double time_min, Rng* rng) {
    obs.time_min = time_min;
    std::vector<InnerDecision> inner;
    for (obs.decision = 0;; ++obs.decision) {
      if (policy_->Decide(obs, /*greedy=*/false, rng).is_stop()) break;
      for (InnerDecision& d : policy_->TakeInnerDecisions()) inner.push_back(std::move(d));
      if (!policy_->WantsAnother()) break;
    }
    return inner;
  }
  static constexpr int kSteps = 12;
  const int kContext = dyps::ContextWidth(kSteps);
  Norms norms_;
  std::unique_ptr<DispatchLearner> learner_;
  std::unique_ptr<DypsModel> policy_;
};

// A role period is an hour of macro steps, whatever K: the trajectory the LSTM reads holds
// ceil(60 min / (K x micro step)) of them.
TEST(DypsPeriod, TheTrajectoryCoversOneHourOfMacroSteps) {
  EXPECT_EQ(dyps::PeriodSteps(1, 5), 12);
  EXPECT_EQ(dyps::PeriodSteps(3, 5), 4);
  EXPECT_EQ(dyps::PeriodSteps(5, 5), 3);  // the default: 25-minute macro steps
  EXPECT_EQ(dyps::PeriodSteps(7, 5), 2);
  EXPECT_EQ(dyps::PeriodSteps(15, 5), 1);
  EXPECT_EQ(MakeDypsLearner(LoadConfig({}, {}))->Architecture().at("period_steps"), 3);
}

// model.yaml records the trajectory length; a folder trained before it did keeps its 12 steps.
TEST_F(Dyps, TheLoaderReadsThePeriodFromTheCardAndTwelveWithoutIt) {
  WeightFile w;
  learner_->ExportWeights(&w);
  ExportNormalizers(norms_.u, norms_.z, norms_.g, &w);
  ModelCard card;
  card.dispatcher = card.variant = "dyps";
  card.architecture = learner_->Architecture();
  card.architecture["period_steps"] = 3;
  EXPECT_EQ(FindLearnedMethod("dyps").load(w, card)->ContextWidth(), dyps::ContextWidth(3));
  card.architecture.erase("period_steps");
  EXPECT_EQ(FindLearnedMethod("dyps").load(w, card)->ContextWidth(), dyps::ContextWidth(12));
}

TEST_F(Dyps, DrawsEachDecidingUavsRoleOncePerRolePeriod) {
  DispatchObservation obs = RandomObs(5, 4, 21, 0.8);
  for (int j = 0; j <= 4; ++j) obs.pair_mask[4 * 5 + j] = 0;  // UAV 4 never decides
  obs.uav_mask[4] = 0;
  int valid = 0;
  for (int i = 0; i < 5; ++i) valid += obs.uav_mask[i];
  ASSERT_GT(valid, 1);
  Rng rng(1);
  std::vector<InnerDecision> first = StepAt(obs, 480, &rng);
  ASSERT_EQ(first.size(), size_t(valid)) << "a role for every UAV that decides, none for others";
  for (const InnerDecision& d : first) {
    EXPECT_TRUE(obs.uav_mask[d.uav]);
    EXPECT_GE(d.key, 0);
    EXPECT_LT(d.key, dyps::kRoles);
    EXPECT_EQ(policy_->RoleOf(d.uav), d.key);
    EXPECT_EQ(d.context[0], 1.f) << "marked as a role decision";
    EXPECT_EQ(d.context[2 + (kSteps - 1) * dyps::kStepFeatures + dyps::kStepPresent], 0.f)
        << "no trajectory before the day's first period";
  }
  for (double t : {485.0, 490.0, 535.0}) EXPECT_TRUE(StepAt(obs, t, &rng).empty()) << t;
  std::vector<InnerDecision> second = StepAt(obs, 540, &rng);  // 9:00, the next period
  ASSERT_EQ(second.size(), size_t(valid));
  // Its trajectories hold the four steps of 8:00-8:59, padded in front.
  const float* steps = &second[0].context[2];
  int present = 0;
  for (int t = 0; t < kSteps; ++t)
    present += steps[t * dyps::kStepFeatures + dyps::kStepPresent] > 0.5f;
  EXPECT_EQ(present, 4);
  EXPECT_EQ(steps[(kSteps - 5) * dyps::kStepFeatures + dyps::kStepPresent], 0.f);
  policy_->Reset(5);
  EXPECT_EQ(StepAt(obs, 540, &rng).size(), size_t(valid)) << "a new episode draws them again";
}

TEST_F(Dyps, TheLearnerScoresRoleDecisionsAsThePolicyDoes) {
  DispatchObservation obs = RandomObs(4, 5, 22, 0.8);
  Rng rng(2);
  StepAt(obs, 480, &rng);
  StepAt(obs, 500, &rng);
  std::vector<InnerDecision> roles = StepAt(obs, 540, &rng);
  ASSERT_FALSE(roles.empty());
  for (const InnerDecision& d : roles) {
    for (int role = 0; role < dyps::kRoles; ++role) {
      DispatchBatch b = ToBatch(obs, norms_);
      b.context = torch::tensor(d.context).view({1, kContext});
      torch::NoGradGuard g;
      PolicyEval e =
          learner_->Evaluate(b, torch::tensor({int64_t(d.uav)}), torch::tensor({int64_t(role)}));
      EXPECT_NEAR(e.logp.item<double>(), policy_->RoleLogProb(d.uav, d.context.data(), role), 1e-5);
      ASSERT_TRUE(e.aux_loss.defined()) << "role rows carry the reward-prediction loss";
    }
  }
}

TEST_F(Dyps, TheRewardPredictionLossTrainsTheTrajectoryEncoder) {
  // Trajectories where the reward is the UAV's first feature: the loss must fall.
  Rng rng(3);
  const int rows = 32;
  std::vector<float> context(size_t(rows) * kContext, 0.f);
  for (int r = 0; r < rows; ++r) {
    float* c = &context[size_t(r) * kContext];
    c[0] = 1;
    for (int t = 0; t < kSteps; ++t) {
      float* step = c + 2 + t * dyps::kStepFeatures;
      step[0] = static_cast<float>(rng.Normal());
      step[dyps::kStepGain] = step[0] > 0 ? 1.f : 0.f;
      step[dyps::kStepPresent] = 1;
    }
  }
  DispatchObservation obs = RandomObs(3, 3, 23, 0.8);
  DispatchBatch single = ToBatch(obs, norms_);
  auto index = torch::zeros({rows}, torch::kInt64);
  DispatchBatch b = SelectRows(single, index);
  b.context = torch::from_blob(context.data(), {rows, kContext}).clone();
  auto uav = torch::zeros({rows}, torch::kInt64), key = torch::zeros({rows}, torch::kInt64);
  FlatAdam adam(learner_->module().parameters(), 1e-2);
  double first = 0, last = 0;
  for (int step = 0; step < 60; ++step) {
    PolicyEval e = learner_->Evaluate(b, uav, key);
    adam.ZeroGrad();
    e.aux_loss.backward();
    adam.Step(10.0);
    (step == 0 ? first : last) = e.aux_loss.item<double>();
  }
  EXPECT_LT(last, 0.5 * first) << "first " << first << " last " << last;
}

}  // namespace
}  // namespace tsrl
