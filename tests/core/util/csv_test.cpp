#include "core/util/csv.h"

#include <gtest/gtest.h>

#include "core/util/error.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using testing::TempDir;
using testing::WriteText;

std::vector<std::vector<std::string>> ReadAll(const std::string& path,
                                              std::vector<bool>* malformed = nullptr) {
  CsvReader csv(path);
  std::vector<std::vector<std::string>> rows;
  while (csv.Next()) {
    rows.emplace_back(csv.fields().begin(), csv.fields().end());
    if (malformed) malformed->push_back(csv.malformed());
  }
  return rows;
}

TEST(CsvReader, SkipsBomAndHandlesCrlfQuotesAndBlankLines) {
  TempDir tmp;
  WriteText(tmp.File("a.csv"),
            "\xEF\xBB\xBF"
            "a,b,c\r\n1,\"x,y\",\"say \"\"hi\"\"\"\r\n\r\n2,,3\n4,5,6");
  auto rows = ReadAll(tmp.File("a.csv"));
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(rows[1], (std::vector<std::string>{"1", "x,y", "say \"hi\""}));
  EXPECT_EQ(rows[2], (std::vector<std::string>{"2", "", "3"}));
  EXPECT_EQ(rows[3], (std::vector<std::string>{"4", "5", "6"}));  // no final newline
}

TEST(CsvReader, ReportsLineNumbersOfRecords) {
  TempDir tmp;
  WriteText(tmp.File("a.csv"), "h\n\nx\ny\n");
  CsvReader csv(tmp.File("a.csv"));
  std::vector<int64_t> lines;
  while (csv.Next()) lines.push_back(csv.line());
  EXPECT_EQ(lines, (std::vector<int64_t>{1, 3, 4}));
}

TEST(CsvReader, FlagsBrokenQuotingWithoutSwallowingFollowingLines) {
  TempDir tmp;
  WriteText(tmp.File("a.csv"), "1,\"open\n2,ok\n3,\"a\"b\n");
  std::vector<bool> malformed;
  auto rows = ReadAll(tmp.File("a.csv"), &malformed);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_TRUE(malformed[0]);
  EXPECT_FALSE(malformed[1]);
  EXPECT_EQ(rows[1][1], "ok");
  EXPECT_TRUE(malformed[2]);
}

TEST(CsvReader, StreamsLinesLongerThanItsBufferAndHashesEveryByte) {
  TempDir tmp;
  std::string big(3 << 20, 'x');  // longer than the 1 MiB initial buffer
  std::string text = "a,b\n" + big + ",1\nlast,2\n";
  WriteText(tmp.File("a.csv"), text);
  CsvReader csv(tmp.File("a.csv"));
  size_t observed = 0;
  csv.set_byte_observer([&](const char*, size_t n) { observed += n; });
  std::vector<size_t> sizes;
  while (csv.Next()) sizes.push_back(csv.field(0).size());
  EXPECT_EQ(sizes, (std::vector<size_t>{1, big.size(), 4}));
  EXPECT_EQ(observed, text.size());
}

TEST(CsvReader, MissingFileIsAUsageErrorNamingIt) {
  try {
    CsvReader csv("/nonexistent/orders.csv");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/orders.csv"), std::string::npos);
  }
}

TEST(CsvLine, QuotesOnlyFieldsThatNeedIt) {
  EXPECT_EQ(CsvLine().Add("a").Add("b,c").Add("say \"x\"").Add(1.5).Add(int64_t{7}).text(),
            "a,\"b,c\",\"say \"\"x\"\"\",1.5,7");
}

}  // namespace
}  // namespace tsrl
