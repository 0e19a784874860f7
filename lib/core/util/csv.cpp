#include "core/util/csv.h"

#include <cmath>
#include <cstring>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {
constexpr size_t kInitialBuffer = 1 << 20;
}

CsvReader::CsvReader(const std::string& path) : path_(path), buffer_(kInitialBuffer) {
  RejectDirectory(path);
  file_ = std::fopen(path.c_str(), "rb");
  if (!file_) throw UsageError("cannot open '" + path + "': " + std::strerror(errno));
  fields_.reserve(32);
}

CsvReader::~CsvReader() {
  if (file_) std::fclose(file_);
}

bool CsvReader::Refill() {
  if (eof_) return false;
  if (begin_ > 0) {
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  if (end_ == buffer_.size()) buffer_.resize(buffer_.size() * 2);  // a line longer than the buffer
  size_t n = std::fread(buffer_.data() + end_, 1, buffer_.size() - end_, file_);
  if (n == 0) {
    if (std::ferror(file_)) throw RuntimeError("read error on '" + path_ + "'");
    eof_ = true;
    return false;
  }
  if (observer_) observer_(buffer_.data() + end_, n);
  end_ += n;
  if (at_file_start_) {
    at_file_start_ = false;
    if (end_ >= 3 && std::memcmp(buffer_.data(), "\xEF\xBB\xBF", 3) == 0) begin_ = 3;
  }
  return true;
}

bool CsvReader::Next() {
  while (true) {
    const char* data = buffer_.data();
    const void* nl = std::memchr(data + begin_, '\n', end_ - begin_);
    if (!nl && !eof_) {
      Refill();
      continue;
    }
    const char* line_begin = buffer_.data() + begin_;
    const char* line_end = nl ? static_cast<const char*>(nl) : buffer_.data() + end_;
    if (!nl && line_begin == line_end) return false;  // end of file
    size_t consumed = static_cast<size_t>(line_end - line_begin) + (nl ? 1 : 0);
    begin_ += consumed;
    bytes_consumed_ += consumed;
    line_ = next_line_++;
    const char* content_end = line_end;
    if (content_end > line_begin && content_end[-1] == '\r') --content_end;
    if (content_end == line_begin) continue;  // blank line
    malformed_ = false;
    if (std::memchr(line_begin, '"', content_end - line_begin))
      SplitQuoted(line_begin, content_end);
    else
      SplitSimple(line_begin, content_end);
    return true;
  }
}

void CsvReader::SplitSimple(const char* begin, const char* end) {
  fields_.clear();
  const char* field = begin;
  for (const char* p = begin; p < end; ++p) {
    if (*p == ',') {
      fields_.emplace_back(field, p - field);
      field = p + 1;
    }
  }
  fields_.emplace_back(field, end - field);
}

void CsvReader::SplitQuoted(const char* begin, const char* end) {
  scratch_.clear();
  scratch_spans_.clear();
  const char* p = begin;
  while (true) {
    size_t start = scratch_.size();
    if (p < end && *p == '"') {
      ++p;
      bool closed = false;
      while (p < end) {
        if (*p == '"') {
          if (p + 1 < end && p[1] == '"') {
            scratch_ += '"';
            p += 2;
            continue;
          }
          ++p;
          closed = true;
          break;
        }
        scratch_ += *p++;
      }
      if (!closed) malformed_ = true;
      while (p < end && *p != ',') {  // text after the closing quote
        malformed_ = true;
        scratch_ += *p++;
      }
    } else {
      while (p < end && *p != ',') scratch_ += *p++;
    }
    scratch_spans_.emplace_back(start, scratch_.size() - start);
    if (p >= end) break;
    ++p;  // the comma
  }
  fields_.clear();
  for (auto [off, len] : scratch_spans_) fields_.emplace_back(scratch_.data() + off, len);
}

void CsvLine::Separator() {
  if (!first_) text_ += ',';
  first_ = false;
}

CsvLine& CsvLine::Add(std::string_view s) {
  Separator();
  if (s.find_first_of(",\"\n\r") == std::string_view::npos) {
    text_ += s;
    return *this;
  }
  text_ += '"';
  for (char c : s) {
    if (c == '"') text_ += '"';
    text_ += c;
  }
  text_ += '"';
  return *this;
}

CsvLine& CsvLine::Add(double value) {
  Separator();
  text_ += FormatDouble(value);
  return *this;
}

CsvLine& CsvLine::Add(int64_t value) {
  Separator();
  text_ += std::to_string(value);
  return *this;
}

CsvLine& CsvLine::AddFixed(double value, int decimals) {
  Separator();
  text_ += FormatFixed(value, decimals);
  return *this;
}

CsvLine& CsvLine::AddFixedOrEmpty(double value, int decimals) {
  return std::isnan(value) ? Add(std::string_view()) : AddFixed(value, decimals);
}

std::string CsvHeader(const std::vector<std::string>& columns) {
  CsvLine line;
  for (const auto& c : columns) line.Add(c);
  return line.Finish();
}

std::vector<size_t> RequireColumns(CsvReader& csv, const std::vector<std::string>& names,
                                   const std::string& hint) {
  return ReadColumns(csv, names, {}, hint);
}

std::vector<size_t> ReadColumns(CsvReader& csv, const std::vector<std::string>& required,
                                const std::vector<std::string>& optional, const std::string& hint) {
  if (!csv.Next()) throw UsageError(csv.path() + ": empty file, expected a header");
  auto find = [&](const std::string& name) {
    size_t i = 0;
    while (i < csv.size() && Trim(csv.field(i)) != name) ++i;
    return i;
  };
  std::vector<size_t> index;
  std::vector<std::string> missing;
  for (const auto& name : required) {
    index.push_back(find(name));
    if (index.back() == csv.size()) missing.push_back(name);
  }
  if (!missing.empty())
    throw UsageError(csv.path() + ":1: missing required column" +
                     (missing.size() > 1 ? "s " : " ") + Join(missing, ", ") + hint);
  for (const auto& name : optional) {
    const size_t i = find(name);
    index.push_back(i == csv.size() ? kNoColumn : i);
  }
  return index;
}

}  // namespace tsrl
