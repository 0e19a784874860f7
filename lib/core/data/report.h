#pragma once
// Counts of rows that were rejected, filtered out or adjusted while reading input, by reason,
// with the first line each reason occurred on. Nothing is dropped silently: every row that does
// not end up in the output is counted under exactly one rejection or filter reason.

#include <cstdint>
#include <string>
#include <vector>

namespace tsrl {

enum class RowFate {
  kRejected,  // could not be parsed
  kFiltered,  // parsed, but outside the configured dates or bbox, or down-sampled
  kAdjusted,  // kept, with a value changed (e.g. a deadline clamped)
  kNote,      // kept as is, but worth knowing (e.g. no accept GPS)
};

const char* RowFateName(RowFate fate);

class RowReport {
 public:
  void Count(RowFate fate, const std::string& reason, int64_t line, int64_t n = 1);
  int64_t Total(RowFate fate) const;
  int64_t Count(const std::string& reason) const;

  struct Entry {
    RowFate fate;
    std::string reason;
    int64_t count = 0;
    int64_t first_line = 0;
  };
  const std::vector<Entry>& entries() const { return entries_; }

  // CSV with columns kind,reason,count,first_line (kind = rejected/filtered/adjusted/note).
  std::string ToCsv() const;
  // A few human lines for stderr.
  std::string Summary(int64_t rows_read, int64_t rows_kept) const;

 private:
  std::vector<Entry> entries_;
};

}  // namespace tsrl
