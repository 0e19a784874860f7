// Multi-head attention, the transformer layer and the masked mean on cases small enough to work
// out by hand.

#include "core/infer/attention.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/infer/weights.h"
#include "core/util/error.h"

namespace tsrl {
namespace {

void PutLinear(WeightFile* w, const std::string& name, int in, int out, float diagonal) {
  std::vector<float> weight(size_t(in) * out, 0.f);
  for (int k = 0; k < std::min(in, out); ++k) weight[size_t(k) * in + k] = diagonal;
  w->Put(name + ".weight", {out, in}, std::move(weight));
  w->Put(name + ".bias", {out}, std::vector<float>(out, 0.f));
}

// q, k, v and o are the identity on width 2.
WeightFile IdentityAttention(const std::string& prefix) {
  WeightFile w;
  for (const char* part : {"q", "k", "v", "o"}) PutLinear(&w, prefix + "." + part + ".0", 2, 2, 1);
  return w;
}

// One query [1, 0] over keys [1, 0] and [0, 1].
const std::vector<float> kQuery = {1, 0}, kKeys = {1, 0, 0, 1};

TEST(MultiHeadAttention, OneHeadIsTheSoftmaxOfScaledDotProducts) {
  MultiHeadAttention a = MultiHeadAttention::FromWeights(IdentityAttention("a"), "a", 1);
  std::vector<float> out(2);
  a.Forward(kQuery.data(), 1, kKeys.data(), 2, nullptr, out.data());
  // Scores [1, 0] / sqrt(2); the output is the probabilities times the values [1, 0], [0, 1].
  const double e = std::exp(1 / std::sqrt(2.0));
  EXPECT_NEAR(out[0], e / (e + 1), 1e-6);
  EXPECT_NEAR(out[1], 1 / (e + 1), 1e-6);
}

TEST(MultiHeadAttention, TwoHeadsAttendOverTheirOwnSlices) {
  MultiHeadAttention a = MultiHeadAttention::FromWeights(IdentityAttention("a"), "a", 2);
  std::vector<float> out(2);
  a.Forward(kQuery.data(), 1, kKeys.data(), 2, nullptr, out.data());
  // Head 0 (width 1): scores [1, 0], values [1, 0]. Head 1: the query's slice is 0, so the
  // scores tie and it averages the values [0, 1].
  const double e = std::exp(1.0);
  EXPECT_NEAR(out[0], e / (e + 1), 1e-6);
  EXPECT_NEAR(out[1], 0.5, 1e-6);
}

TEST(MultiHeadAttention, MaskedKeysAreLeftOutAndNoKeyLeftAttendsUniformly) {
  MultiHeadAttention a = MultiHeadAttention::FromWeights(IdentityAttention("a"), "a", 1);
  std::vector<float> out(2);
  const uint8_t second_only[2] = {0, 1}, none[2] = {0, 0};
  a.Forward(kQuery.data(), 1, kKeys.data(), 2, second_only, out.data());
  EXPECT_FLOAT_EQ(out[0], 0);
  EXPECT_FLOAT_EQ(out[1], 1);
  // As libtorch's masked_fill(-1e9): every score equal, so the mean of all values.
  a.Forward(kQuery.data(), 1, kKeys.data(), 2, none, out.data());
  EXPECT_FLOAT_EQ(out[0], 0.5);
  EXPECT_FLOAT_EQ(out[1], 0.5);
}

TEST(MultiHeadAttention, HeadsMustDivideTheWidth) {
  try {
    MultiHeadAttention::FromWeights(IdentityAttention("a"), "a", 3);
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "a: 3 heads do not divide width 2");
  }
}

// With its attention output and feed-forward output zero, a post-norm layer is two layer norms:
// LN2(LN1(x)), and a normalised row normalises to itself but for the epsilon.
TEST(TransformerLayer, WithSilentSublayersItIsTheLayerNorms) {
  WeightFile w;
  for (const char* part : {"q", "k", "v"})
    PutLinear(&w, std::string("t.attn.") + part + ".0", 2, 2, 1);
  PutLinear(&w, "t.attn.o.0", 2, 2, 0);
  PutLinear(&w, "t.ff.0", 2, 3, 1);
  PutLinear(&w, "t.ff.1", 3, 2, 0);
  for (const char* norm : {"t.norm1", "t.norm2"}) {
    w.Put(std::string(norm) + ".weight", {2}, {1, 1});
    w.Put(std::string(norm) + ".bias", {2}, {0, 0});
  }
  TransformerLayer t = TransformerLayer::FromWeights(w, "t", 1);
  std::vector<float> x = {3, 1, -2, 2};
  t.Forward(x.data(), 2, nullptr);
  // Rows [3, 1] and [-2, 2] have means 2 and 0 and variances 1 and 4: both become [1, -1] and
  // [-1, 1], scaled by 1 / sqrt(1 + eps / var).
  EXPECT_NEAR(x[0], 1, 1e-4);
  EXPECT_NEAR(x[1], -1, 1e-4);
  EXPECT_NEAR(x[2], -1, 1e-4);
  EXPECT_NEAR(x[3], 1, 1e-4);
}

TEST(MaskedMean, AveragesTheRowsWithMaskOneAndIsZeroWithoutAny) {
  const std::vector<float> rows = {1, 2, 3, 4, 5, 6};
  const uint8_t mask[3] = {1, 0, 1}, none[3] = {0, 0, 0};
  std::vector<float> mean;
  MaskedMean(rows.data(), mask, 3, 2, &mean);
  EXPECT_EQ(mean, (std::vector<float>{3, 4}));
  MaskedMean(rows.data(), none, 3, 2, &mean);
  EXPECT_EQ(mean, (std::vector<float>{0, 0}));
}

}  // namespace
}  // namespace tsrl
