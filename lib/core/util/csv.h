#pragma once
// Streaming CSV reading and writing.
//
// The reader never holds more than one buffer of the file, so a 300 MB LaDe file streams in
// constant memory. A record is one line: CRLF and LF both end it, a UTF-8 BOM at the start of
// the file is skipped, fields may be quoted ("a,b" and "" escapes). A quoted field may not span
// lines (no LaDe or Open-Meteo field does); an open quote at the end of a line, or text after a
// closing quote, marks the record malformed so the caller can count it instead of losing the
// rest of the file inside one runaway field.

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace tsrl {

class CsvReader {
 public:
  // Opens `path`; throws UsageError naming the file if it cannot be read.
  explicit CsvReader(const std::string& path);
  ~CsvReader();
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;

  // Called with every raw byte of the file in order (used to hash the source while parsing).
  void set_byte_observer(std::function<void(const char*, size_t)> observer) {
    observer_ = std::move(observer);
  }

  // Reads the next record; false at end of file. Blank lines are skipped. The fields stay valid
  // until the next call.
  bool Next();
  const std::vector<std::string_view>& fields() const { return fields_; }
  std::string_view field(size_t i) const { return fields_[i]; }
  size_t size() const { return fields_.size(); }
  // 1-based line number of the current record.
  int64_t line() const { return line_; }
  bool malformed() const { return malformed_; }
  const std::string& path() const { return path_; }
  uint64_t bytes_consumed() const { return bytes_consumed_; }

 private:
  bool Refill();
  void SplitSimple(const char* begin, const char* end);
  void SplitQuoted(const char* begin, const char* end);

  std::string path_;
  std::FILE* file_ = nullptr;
  std::vector<char> buffer_;
  size_t begin_ = 0, end_ = 0;
  bool eof_ = false;
  bool at_file_start_ = true;
  int64_t next_line_ = 1, line_ = 0;
  uint64_t bytes_consumed_ = 0;
  bool malformed_ = false;
  std::vector<std::string_view> fields_;
  std::string scratch_;
  std::vector<std::pair<size_t, size_t>> scratch_spans_;
  std::function<void(const char*, size_t)> observer_;
};

// Builds one CSV line with quoting where needed.
class CsvLine {
 public:
  CsvLine& Add(std::string_view text);
  CsvLine& Add(const char* text) { return Add(std::string_view(text)); }
  CsvLine& Add(const std::string& text) { return Add(std::string_view(text)); }
  CsvLine& Add(double value);  // shortest round-trip text
  CsvLine& Add(int64_t value);
  CsvLine& Add(int value) { return Add(static_cast<int64_t>(value)); }
  CsvLine& Add(size_t value) { return Add(static_cast<int64_t>(value)); }
  CsvLine& AddFixed(double value, int decimals);
  // AddFixed, or an empty field for NaN (a statistic that cannot be estimated, e.g. a spread over
  // one training run).
  CsvLine& AddFixedOrEmpty(double value, int decimals);
  // The line with its trailing newline.
  std::string Finish() const { return text_ + "\n"; }
  const std::string& text() const { return text_; }

 private:
  void Separator();
  std::string text_;
  bool first_ = true;
};

std::string CsvHeader(const std::vector<std::string>& columns);

// Reads the header record and returns the index of each named column, in order. Throws
// UsageError naming the file and every missing column (and `hint`, if given).
std::vector<size_t> RequireColumns(CsvReader& csv, const std::vector<std::string>& names,
                                   const std::string& hint = "");
// The same for `required`, followed by the index of each `optional` column, kNoColumn for one
// the file lacks (a column newer files have and older ones do not).
constexpr size_t kNoColumn = static_cast<size_t>(-1);
std::vector<size_t> ReadColumns(CsvReader& csv, const std::vector<std::string>& required,
                                const std::vector<std::string>& optional,
                                const std::string& hint = "");

}  // namespace tsrl
