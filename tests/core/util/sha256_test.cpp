#include "core/util/sha256.h"

#include <gtest/gtest.h>

#include "core/util/error.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

TEST(Sha256, MatchesFipsVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, StreamingEqualsOneShot) {
  std::string text;
  for (int i = 0; i < 1000; ++i) text += std::to_string(i * 7919) + ",";
  Sha256 h;
  for (size_t i = 0; i < text.size(); i += 37) h.Update(text.substr(i, 37));
  EXPECT_EQ(h.HexDigest(), Sha256Hex(text));
  testing::TempDir tmp;
  testing::WriteText(tmp.File("f"), text);
  EXPECT_EQ(Sha256OfFile(tmp.File("f")), Sha256Hex(text));
}

// A copy carries the state so far and then goes its own way.
TEST(Sha256, ACopyContinuesFromTheStateItWasCopiedAt) {
  Sha256 a;
  a.Update("ab");
  Sha256 b = a;
  a.Update("c");
  b.Update("d");
  EXPECT_EQ(a.HexDigest(), Sha256Hex("abc"));
  EXPECT_EQ(b.HexDigest(), Sha256Hex("abd"));
}

TEST(Sha256, AFileThatCannotBeReadIsAUsageErrorNamingIt) {
  try {
    Sha256OfFile("/nonexistent/orders.csv");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "cannot open '/nonexistent/orders.csv'");
  }
  testing::TempDir tmp;  // a directory opens, but reading it fails
  EXPECT_THROW(Sha256OfFile(tmp.path()), UsageError);
}

}  // namespace
}  // namespace tsrl
