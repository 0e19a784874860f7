#include "core/data/report.h"

#include "core/util/csv.h"

namespace tsrl {

const char* RowFateName(RowFate fate) {
  switch (fate) {
    case RowFate::kRejected:
      return "rejected";
    case RowFate::kFiltered:
      return "filtered";
    case RowFate::kAdjusted:
      return "adjusted";
    case RowFate::kNote:
      return "note";
  }
  return "?";
}

void RowReport::Count(RowFate fate, const std::string& reason, int64_t line, int64_t n) {
  for (auto& e : entries_) {
    if (e.fate == fate && e.reason == reason) {
      e.count += n;
      if (line > 0 && (e.first_line == 0 || line < e.first_line)) e.first_line = line;
      return;
    }
  }
  entries_.push_back({fate, reason, n, line});
}

int64_t RowReport::Total(RowFate fate) const {
  int64_t total = 0;
  for (const auto& e : entries_)
    if (e.fate == fate) total += e.count;
  return total;
}

int64_t RowReport::Count(const std::string& reason) const {
  for (const auto& e : entries_)
    if (e.reason == reason) return e.count;
  return 0;
}

std::string RowReport::ToCsv() const {
  std::string out = CsvHeader({"kind", "reason", "count", "first_line"});
  for (RowFate fate : {RowFate::kRejected, RowFate::kFiltered, RowFate::kAdjusted, RowFate::kNote})
    for (const auto& e : entries_)
      if (e.fate == fate)
        out +=
            CsvLine().Add(RowFateName(fate)).Add(e.reason).Add(e.count).Add(e.first_line).Finish();
  return out;
}

std::string RowReport::Summary(int64_t rows_read, int64_t rows_kept) const {
  std::string out = "read " + std::to_string(rows_read) + " rows: kept " +
                    std::to_string(rows_kept) + ", rejected " +
                    std::to_string(Total(RowFate::kRejected)) + ", filtered " +
                    std::to_string(Total(RowFate::kFiltered)) + "\n";
  for (RowFate fate : {RowFate::kRejected, RowFate::kFiltered, RowFate::kAdjusted, RowFate::kNote})
    for (const auto& e : entries_)
      if (e.fate == fate)
        out += "  " + std::string(RowFateName(fate)) + " " + e.reason + ": " +
               std::to_string(e.count) + " (first at line " + std::to_string(e.first_line) + ")\n";
  return out;
}

}  // namespace tsrl
