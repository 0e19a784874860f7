#include "core/util/sha256.h"

#include <gtest/gtest.h>

#include "support/test_support.h"

namespace tsrl {
namespace {

class Sha256Both : public ::testing::TestWithParam<bool> {
 protected:
  void SetUp() override { was_ = Sha256::SetAcceleratedForTesting(GetParam()); }
  void TearDown() override { Sha256::SetAcceleratedForTesting(was_); }
  bool was_ = false;
};

// The CPU's SHA instructions (where it has them) and the portable code give the same digests.
INSTANTIATE_TEST_SUITE_P(ShaInstructions, Sha256Both, ::testing::Bool());

TEST_P(Sha256Both, MatchesFipsVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST_P(Sha256Both, StreamingEqualsOneShot) {
  std::string text;
  for (int i = 0; i < 1000; ++i) text += std::to_string(i * 7919) + ",";
  Sha256 h;
  for (size_t i = 0; i < text.size(); i += 37) h.Update(text.substr(i, 37));
  EXPECT_EQ(h.HexDigest(), Sha256Hex(text));
  testing::TempDir tmp;
  testing::WriteText(tmp.File("f"), text);
  EXPECT_EQ(Sha256OfFile(tmp.File("f")), Sha256Hex(text));
}

}  // namespace
}  // namespace tsrl
