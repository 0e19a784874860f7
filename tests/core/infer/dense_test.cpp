// The torch-free dense blocks against hand-computed values (docs/model.md: the libtorch parity
// tests in tests/learn check the same blocks against libtorch at trained sizes).

#include "core/infer/dense.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/infer/weights.h"
#include "core/util/error.h"

namespace tsrl {
namespace {

// in = 2, out = 3 (the plain-loop kernel): W = [[1, -2, 3], [-4, 5, -6]], b = [0.5, -1, 0].
DenseLayer SmallLayer(Activation act) {
  DenseLayer l;
  l.in = 2;
  l.out = 3;
  l.weight = {1, -2, 3, -4, 5, -6};  // in x out
  l.bias = {0.5f, -1, 0};
  l.act = act;
  return l;
}

TEST(DenseForward, SmallLayerIsXTimesWPlusBThenTheActivation) {
  const std::vector<float> x = {1, 1, 2, 0};  // two rows
  std::vector<float> y(6);
  // Row 1: [1 - 4, -2 + 5, 3 - 6] + b = [-2.5, 2, -3]; row 2: [2, -4, 6] + b = [2.5, -5, 6].
  DenseForward(SmallLayer(Activation::kNone), x.data(), 2, y.data());
  EXPECT_EQ(y, (std::vector<float>{-2.5f, 2, -3, 2.5f, -5, 6}));
  DenseForward(SmallLayer(Activation::kRelu), x.data(), 2, y.data());
  EXPECT_EQ(y, (std::vector<float>{0, 2, 0, 2.5f, 0, 6}));
  DenseForward(SmallLayer(Activation::kTanh), x.data(), 2, y.data());
  const double expected[6] = {-2.5, 2, -3, 2.5, -5, 6};
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(y[k], std::tanh(expected[k]), 1e-6) << k;
}

// out = 32 takes the blocked kernel (rows in fours, then the rest): with W[0][j] = j + 1,
// W[1][j] = (-1)^j, b_j = j / 2 and row r = [r, 1], y[r][j] = r (j + 1) + (-1)^j + j / 2,
// exact in float.
TEST(DenseForward, BlockedKernelMatchesTheFormulaOnEveryRowAndColumn) {
  DenseLayer l;
  l.in = 2;
  l.out = 32;
  for (int j = 0; j < 32; ++j) l.weight.push_back(float(j + 1));
  for (int j = 0; j < 32; ++j) l.weight.push_back(j % 2 ? -1.f : 1.f);
  for (int j = 0; j < 32; ++j) l.bias.push_back(j / 2.f);
  const int rows = 6;  // one block of four and two single rows
  std::vector<float> x;
  for (int r = 0; r < rows; ++r) x.insert(x.end(), {float(r), 1.f});
  std::vector<float> y(rows * 32);
  DenseForward(l, x.data(), rows, y.data());
  for (int r = 0; r < rows; ++r)
    for (int j = 0; j < 32; ++j)
      EXPECT_EQ(y[r * 32 + j], r * (j + 1) + (j % 2 ? -1 : 1) + j / 2.f) << r << "," << j;
  l.act = Activation::kRelu;
  for (auto& b : l.bias) b = -1000;  // every output negative
  DenseForward(l, x.data(), rows, y.data());
  for (float v : y) EXPECT_EQ(v, 0.f);
}

TEST(LayerNorm, NormalisesEachRowThenScalesAndShifts) {
  // Row [1, 2, 3, 4]: mean 2.5, variance 1.25.
  std::vector<float> x = {1, 2, 3, 4, 5, 5, 5, 5};
  const std::vector<float> gamma = {1, 1, 2, 1}, beta = {0, 0, 0, 1};
  LayerNormForward(gamma.data(), beta.data(), 4, x.data(), 2);
  const double inv = 1 / std::sqrt(1.25 + 1e-5);
  EXPECT_NEAR(x[0], -1.5 * inv, 1e-6);
  EXPECT_NEAR(x[1], -0.5 * inv, 1e-6);
  EXPECT_NEAR(x[2], 2 * 0.5 * inv, 1e-6);
  EXPECT_NEAR(x[3], 1.5 * inv + 1, 1e-6);
  // A constant row has no spread: every value becomes beta.
  EXPECT_EQ(std::vector<float>(x.begin() + 4, x.end()), beta);
}

// torch's nn.Linear layout, out x in.
void PutLinear(WeightFile* w, const std::string& name, std::vector<int64_t> shape,
               std::vector<float> weight, std::vector<float> bias) {
  w->Put(name + ".weight", shape, std::move(weight));
  w->Put(name + ".bias", {shape[0]}, std::move(bias));
}

TEST(Mlp, FromWeightsTransposesTorchLayoutAndSkipsTheLastActivation) {
  WeightFile w;
  // Layer 0: 2 -> 2, rows of torch's weight are outputs: h = relu([x0 - x1, 2 x1] + [0, -1]).
  PutLinear(&w, "net.0", {2, 2}, {1, -1, 0, 2}, {0, -1});
  // Layer 1: 2 -> 1, y = 3 h0 - h1 - 10 (no ReLU on the last layer: stays negative).
  PutLinear(&w, "net.1", {1, 2}, {3, -1}, {-10});
  Mlp mlp = Mlp::FromWeights(w, "net", Activation::kRelu);
  EXPECT_EQ(mlp.in(), 2);
  EXPECT_EQ(mlp.out(), 1);
  const std::vector<float> x = {3, 1, 0, 2};
  const float* y = mlp.Forward(x.data(), 2);
  // Row [3, 1]: h = [2, 1], y = 6 - 1 - 10 = -5. Row [0, 2]: h = relu([-2, 3]) = [0, 3], y = -13.
  EXPECT_EQ(y[0], -5.f);
  EXPECT_EQ(y[1], -13.f);
  // Copies share the weights and keep their own scratch.
  Mlp copy = mlp;
  EXPECT_EQ(copy.Forward(x.data(), 1)[0], -5.f);
  EXPECT_EQ(&copy.layers(), &mlp.layers());
}

TEST(Mlp, ALayerWithANormIsNormalisedBeforeItsActivation) {
  WeightFile w;
  PutLinear(&w, "net.0", {2, 1}, {1, -1}, {0, 0});  // [x, -x]
  w.Put("net.0.norm.weight", {2}, {1, 1});
  w.Put("net.0.norm.bias", {2}, {0, 0});
  PutLinear(&w, "net.1", {1, 2}, {1, 1}, {0});  // y = h0 + h1
  Mlp mlp = Mlp::FromWeights(w, "net", Activation::kRelu);
  // x = 2: [2, -2] (mean 0, variance 4) normalises to [2, -2] / sqrt(4 + 1e-5); ReLU keeps the
  // first.
  const float x = 2;
  EXPECT_NEAR(mlp.Forward(&x, 1)[0], 2 / std::sqrt(4 + 1e-5), 1e-6);
}

TEST(Mlp, MismatchedOrMissingLayersAreUsageErrors) {
  WeightFile w;
  PutLinear(&w, "net.0", {2, 3}, std::vector<float>(6, 0.f), {0, 0});
  PutLinear(&w, "net.1", {1, 4}, std::vector<float>(4, 0.f), {0});
  try {
    Mlp::FromWeights(w, "net", Activation::kTanh);
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "layer net.1 takes 4 inputs, the previous gives 2");
  }
  try {
    Mlp::FromWeights(w, "actor", Activation::kTanh);
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "no layers named actor.0.weight");
  }
}

}  // namespace
}  // namespace tsrl
