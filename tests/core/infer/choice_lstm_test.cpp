// Masked softmax and choice, and the LSTM cell, on hand-computed cases.

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/infer/choice.h"
#include "core/infer/lstm.h"
#include "core/infer/weights.h"
#include "core/util/error.h"
#include "core/util/rng.h"

namespace tsrl {
namespace {

TEST(SoftmaxOf, IsExpOverSumAndMaskedEntriesGetZero) {
  const float logits[3] = {0, std::log(3.f), kMaskedLogitF};
  std::vector<double> p;
  SoftmaxOf(logits, 3, &p);
  ASSERT_EQ(p.size(), 3u);
  EXPECT_NEAR(p[0], 0.25, 1e-7);
  EXPECT_NEAR(p[1], 0.75, 1e-7);
  EXPECT_EQ(p[2], 0.0);
}

TEST(ChooseIndex, GreedyIsTheArgmaxAndSamplingFollowsTheSoftmax) {
  const float logits[4] = {kMaskedLogitF, 0, std::log(3.f), kMaskedLogitF};
  EXPECT_EQ(ChooseIndex(logits, 4, /*greedy=*/true, nullptr), 2);
  Rng rng(7);
  int count[4] = {0, 0, 0, 0};
  const int draws = 20000;
  for (int k = 0; k < draws; ++k) ++count[ChooseIndex(logits, 4, /*greedy=*/false, &rng)];
  EXPECT_EQ(count[0], 0);  // never a masked entry
  EXPECT_EQ(count[3], 0);
  // 0.25 and 0.75: the binomial standard deviation of the share is 0.003.
  EXPECT_NEAR(count[1] / double(draws), 0.25, 0.015);
  EXPECT_NEAR(count[2] / double(draws), 0.75, 0.015);
}

double Sigmoid(double x) { return 1 / (1 + std::exp(-x)); }

// A one-unit LSTM on one input: gates (i, f, g, o) get x W_ih + b_ih + h W_hh + b_hh.
WeightFile OneUnitLstm() {
  WeightFile w;
  w.Put("lstm.ih.0.weight", {4, 1}, {0.5f, -0.5f, 1.f, 2.f});
  w.Put("lstm.ih.0.bias", {4}, {0, 0, 0, 0});
  w.Put("lstm.hh.0.weight", {4, 1}, {1, 1, 1, 1});
  w.Put("lstm.hh.0.bias", {4}, {0.1f, 0.2f, 0.3f, 0.4f});
  return w;
}

// One step of the cell from (h, c) on input x, in double.
void Step(double x, double* h, double* c) {
  const double wi[4] = {0.5, -0.5, 1, 2}, bh[4] = {0.1, 0.2, 0.3, 0.4};
  double pre[4];
  for (int k = 0; k < 4; ++k) pre[k] = wi[k] * x + *h + bh[k];
  *c = Sigmoid(pre[1]) * *c + Sigmoid(pre[0]) * std::tanh(pre[2]);
  *h = Sigmoid(pre[3]) * std::tanh(*c);
}

TEST(Lstm, OneUnitFollowsTheCellEquations) {
  Lstm lstm = Lstm::FromWeights(OneUnitLstm(), "lstm");
  EXPECT_EQ(lstm.input(), 1);
  EXPECT_EQ(lstm.hidden(), 1);
  // First step from zeros on x = 1: gates [0.6, -0.3, 1.3, 2.4].
  const float x[2] = {1, -1};
  float h = 0;
  lstm.Run(x, 1, &h);
  const double c1 = Sigmoid(0.6) * std::tanh(1.3);
  EXPECT_NEAR(h, Sigmoid(2.4) * std::tanh(c1), 1e-6);
  double hd = 0, cd = 0;
  Step(1, &hd, &cd);
  Step(-1, &hd, &cd);
  lstm.Run(x, 2, &h);
  EXPECT_NEAR(h, hd, 1e-6);
}

TEST(Lstm, RunFromContinuesAStateAndReportsTheCell) {
  Lstm lstm = Lstm::FromWeights(OneUnitLstm(), "lstm");
  const float x = 0.25f, h0 = 0.5f, c0 = -0.75f;
  float h = 0, c = 0;
  lstm.RunFrom(&h0, &c0, &x, 1, &h, &c);
  double hd = 0.5, cd = -0.75;
  Step(0.25, &hd, &cd);
  EXPECT_NEAR(h, hd, 1e-6);
  EXPECT_NEAR(c, cd, 1e-6);
  // No steps: the state comes back unchanged (zeros from Run).
  lstm.RunFrom(&h0, &c0, nullptr, 0, &h, &c);
  EXPECT_EQ(h, h0);
  EXPECT_EQ(c, c0);
  lstm.Run(nullptr, 0, &h);
  EXPECT_EQ(h, 0.f);
}

TEST(Lstm, WeightsOfAnotherShapeAreAUsageError) {
  WeightFile w = OneUnitLstm();
  w.Put("lstm.hh.0.weight", {4, 2}, {1, 1, 1, 1, 1, 1, 1, 1});  // H = 2 but 4H = 4
  try {
    Lstm::FromWeights(w, "lstm");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "lstm: not an LSTM layer (expected ih 4H x I and hh 4H x H)");
  }
}

}  // namespace
}  // namespace tsrl
