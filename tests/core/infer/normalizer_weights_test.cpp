// The observation normaliser and the weight file format, torch-free.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/infer/normalizer.h"
#include "core/infer/weights.h"
#include "core/util/error.h"
#include "core/util/sha256.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

TEST(RunningMeanStd, UpdateMergesTheBatchWithThePriorCount) {
  RunningMeanStd n(1, 1e-4);  // prior: mean 0, variance 1, count 1e-4
  const float batch[4] = {1, 2, 3, 4};
  n.Update(batch, 4);
  // Batch mean 2.5, variance 1.25, count 4; Chan et al.'s merge with the prior.
  const double total = 4 + 1e-4;
  EXPECT_NEAR(n.mean()[0], 2.5 * 4 / total, 1e-12);
  EXPECT_NEAR(n.var()[0], (1e-4 + 1.25 * 4 + 2.5 * 2.5 * 1e-4 * 4 / total) / total, 1e-12);
  EXPECT_DOUBLE_EQ(n.count(), total);
}

TEST(RunningMeanStd, TwoBatchesGiveTheStatisticsOfOneAndNormaliseClips) {
  const float all[6] = {1, 10, 2, 20, 3, 60};  // rows x 2 dims
  RunningMeanStd once(2, 0), twice(2, 0);
  once.Update(all, 3);
  twice.Update(all, 1);
  twice.Update(all + 2, 2);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(twice.mean()[k], once.mean()[k], 1e-12);
    EXPECT_NEAR(twice.var()[k], once.var()[k], 1e-12);
  }
  EXPECT_NEAR(once.mean()[1], 30, 1e-12);
  EXPECT_NEAR(once.var()[1], (400 + 100 + 900) / 3.0, 1e-9);
  float x[2] = {3, 30 + 100 * float(std::sqrt(1400 / 3.0))};
  once.Normalize(x, 1, /*clip=*/10);
  EXPECT_NEAR(x[0], 1 / std::sqrt(2 / 3.0 + 1e-8), 1e-6);
  EXPECT_EQ(x[1], 10.f);  // 100 standard deviations, clipped
}

TEST(RewardScaler, DividesByTheRunningStdOfTheDiscountedReturn) {
  RewardScaler s(1, 0.5);
  // Return 1 after the first reward: the statistics become mean 1 / 1.0001, variance
  // (1e-4 + 1e-4 / 1.0001) / 1.0001 from the prior (0, 1, 1e-4).
  const float r = s.Scale(0, 1, false);
  const double var = (1e-4 + 1e-4 / 1.0001) / 1.0001;
  EXPECT_NEAR(r, 1 / std::sqrt(var + 1e-8), 1e-3);
  EXPECT_EQ(s.returns()[0], 1.0);
  s.Scale(0, 2, true);  // return 0.5 + 2, then reset by the terminal step
  EXPECT_EQ(s.returns()[0], 0.0);
}

TEST(Normalizer, SavedStatisticsLoadBack) {
  RunningMeanStd n(2);
  n.Set({1.5, -2}, {4, 0.25}, 12);
  WeightFile w;
  SaveNormalizer(&w, "norm", n);
  RunningMeanStd back = LoadNormalizer(w, "norm", 2);
  EXPECT_EQ(back.mean(), n.mean());
  EXPECT_EQ(back.var(), n.var());
  EXPECT_EQ(back.count(), 12);
  EXPECT_THROW(LoadNormalizer(w, "norm", 3), UsageError);  // another width
}

WeightFile TwoTensors() {
  WeightFile w;
  w.Put("a.weight", {2, 3}, {1, 2, 3, 4, 5, 6});
  w.Put("b", {1}, {-0.5f});
  return w;
}

std::string ErrorOf(const std::string& path) {
  try {
    WeightFile::Load(path);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "no UsageError";
}

TEST(WeightFile, SaveAndLoadRoundTripEveryTensor) {
  testing::TempDir tmp;
  TwoTensors().Save(tmp.File("w.bin"));
  WeightFile back = WeightFile::Load(tmp.File("w.bin"));
  ASSERT_EQ(back.tensors().size(), 2u);
  EXPECT_EQ(back.Get("a.weight", {2, 3}).data, (std::vector<float>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(back.Get("b").data, std::vector<float>{-0.5f});
  EXPECT_EQ(back.Get("a.weight").rows(), 2);
  EXPECT_EQ(back.Get("a.weight").cols(), 3);
}

// The layout of docs/formats.md §9.1, written out byte by byte: magic, payload length, payload,
// the payload's SHA-256 in hex.
TEST(WeightFile, TheFileIsTheDocumentedLayout) {
  testing::TempDir tmp;
  WeightFile w;
  w.Put("b", {1}, {-0.5f});
  w.Save(tmp.File("w.bin"));
  std::string payload;
  auto u32 = [&](uint32_t v) { payload.append(reinterpret_cast<const char*>(&v), 4); };
  u32(1);          // tensors
  u32(1);          // name length
  payload += "b";  // name
  u32(1);          // rank
  u32(1);          // dims
  const float v = -0.5f;
  payload.append(reinterpret_cast<const char*>(&v), 4);
  const uint64_t size = payload.size();
  std::string expected = "TSRLW2\n";
  expected.append(reinterpret_cast<const char*>(&size), 8);
  expected += payload + Sha256Hex(payload);
  EXPECT_EQ(testing::ReadText(tmp.File("w.bin")), expected);
}

TEST(WeightFile, MissingTensorsAndOtherShapesNameFileAndTensor) {
  testing::TempDir tmp;
  TwoTensors().Save(tmp.File("w.bin"));
  WeightFile w = WeightFile::Load(tmp.File("w.bin"));
  try {
    w.Get("c");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_EQ(std::string(e.what()),
              tmp.File("w.bin") + ": no tensor 'c' (was it written by this tsrl?)");
  }
  try {
    w.Get("a.weight", {3, 2});
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_EQ(std::string(e.what()),
              tmp.File("w.bin") + ": tensor 'a.weight' has shape [2, 3], expected [3, 2]");
  }
  EXPECT_THROW(w.Put("d", {2, 2}, {1, 2, 3}), std::invalid_argument);
}

TEST(WeightFile, DamagedFilesAreUsageErrors) {
  testing::TempDir tmp;
  const std::string path = tmp.File("w.bin");
  TwoTensors().Save(path);
  const std::string good = testing::ReadText(path);

  testing::WriteText(path, "PK\x03\x04 a zip file");
  EXPECT_EQ(ErrorOf(path), path + ": not a tsrl weight file");

  testing::WriteText(path, good.substr(0, good.size() - 10));
  EXPECT_EQ(ErrorOf(path), path + ": damaged weight file (its length does not match the header)");

  std::string flipped = good;
  flipped[7 + 8 + 20] ^= 1;  // a byte inside the payload
  testing::WriteText(path, flipped);
  EXPECT_EQ(ErrorOf(path), path + ": damaged weight file (checksum mismatch)");

  WeightFile nan;
  nan.Put("x", {2}, {1, std::numeric_limits<float>::quiet_NaN()});
  nan.Save(path);
  EXPECT_EQ(ErrorOf(path), path + ": tensor 'x' holds non-finite values (NaN or inf): the " +
                               "training diverged or the file is damaged");
}

// A file of the first layout (no checksum) holding one tensor's header; its values follow.
std::string LegacyFileHead(const std::string& name, const std::vector<uint32_t>& dims) {
  std::string file = "TSRLW1\n";
  auto u32 = [&](uint32_t v) { file.append(reinterpret_cast<const char*>(&v), 4); };
  u32(1);  // tensors
  u32(static_cast<uint32_t>(name.size()));
  file += name;
  u32(static_cast<uint32_t>(dims.size()));
  for (uint32_t d : dims) u32(d);
  return file;
}

TEST(WeightFile, TheFirstLayoutWithoutAChecksumIsStillRead) {
  testing::TempDir tmp;
  std::string file = LegacyFileHead("b", {1});
  const float v = 2.5f;
  file.append(reinterpret_cast<const char*>(&v), 4);
  testing::WriteText(tmp.File("w.bin"), file);
  EXPECT_EQ(WeightFile::Load(tmp.File("w.bin")).Get("b", {1}).data, std::vector<float>{2.5f});
}

// A tensor that claims more values than the file holds is refused before anything is allocated
// (the first layout has no checksum to catch it first).
TEST(WeightFile, LengthFieldsAreBoundedByTheBytesLeft) {
  testing::TempDir tmp;
  testing::WriteText(tmp.File("w.bin"), LegacyFileHead("x", {1u << 30, 1u << 30}));  // 2^60 floats
  EXPECT_EQ(ErrorOf(tmp.File("w.bin")), tmp.File("w.bin") + ": damaged weight file (size of x)");
}

}  // namespace
}  // namespace tsrl
