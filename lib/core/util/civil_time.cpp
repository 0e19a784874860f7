#include "core/util/civil_time.h"

#include <cstdio>
#include <ctime>

#include "core/util/strings.h"

namespace tsrl {

namespace {

// Howard Hinnant's days_from_civil / civil_from_days.
int32_t DaysFromCivil(int y, unsigned m, unsigned d) {
  y -= m <= 2;
  const int era = (y >= 0 ? y : y - 399) / 400;
  const unsigned yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<int>(doe) - 719468;
}

bool ParseDigits(std::string_view s, int* out) {
  if (s.empty()) return false;
  int v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  *out = v;
  return true;
}

}  // namespace

Date DateFromYmd(int year, int month, int day) {
  return Date{DaysFromCivil(year, static_cast<unsigned>(month), static_cast<unsigned>(day))};
}

void YmdFromDate(Date date, int* year, int* month, int* day) {
  int32_t z = date.days + 719468;
  const int era = (z >= 0 ? z : z - 146096) / 146097;
  const unsigned doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const int y = static_cast<int>(yoe) + era * 400;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  const unsigned d = doy - (153 * mp + 2) / 5 + 1;
  const unsigned m = mp < 10 ? mp + 3 : mp - 9;
  *year = y + (m <= 2);
  *month = static_cast<int>(m);
  *day = static_cast<int>(d);
}

bool IsValidYmd(int year, int month, int day) {
  if (month < 1 || month > 12 || day < 1 || day > 31) return false;
  int y, m, d;
  YmdFromDate(DateFromYmd(year, month, day), &y, &m, &d);
  return y == year && m == month && d == day;
}

std::optional<Date> ParseIsoDate(std::string_view s) {
  s = Trim(s);
  if (s.size() != 10 || s[4] != '-' || s[7] != '-') return std::nullopt;
  int y, m, d;
  if (!ParseDigits(s.substr(0, 4), &y) || !ParseDigits(s.substr(5, 2), &m) ||
      !ParseDigits(s.substr(8, 2), &d) || !IsValidYmd(y, m, d))
    return std::nullopt;
  return DateFromYmd(y, m, d);
}

std::string FormatIsoDate(Date date) {
  int y, m, d;
  YmdFromDate(date, &y, &m, &d);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02d", y, m, d);
  return buf;
}

std::string FormatSlashDate(Date date) {
  int y, m, d;
  YmdFromDate(date, &y, &m, &d);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%04d/%02d/%02d", y, m, d);
  return buf;
}

std::optional<int> ParseClock(std::string_view s) {
  s = Trim(s);
  size_t colon = s.find(':');
  if (colon == std::string_view::npos) return std::nullopt;
  int h, m;
  if (!ParseDigits(s.substr(0, colon), &h) || !ParseDigits(s.substr(colon + 1), &m))
    return std::nullopt;
  if (s.size() - colon - 1 != 2 || h > 24 || m > 59 || (h == 24 && m != 0)) return std::nullopt;
  return h * 60 + m;
}

std::string FormatClock(int minutes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%02d:%02d", minutes / 60, minutes % 60);
  return buf;
}

std::optional<int64_t> ParseIsoMinute(std::string_view s) {
  s = Trim(s);
  if (s.size() < 16 || s[10] != 'T') return std::nullopt;
  auto date = ParseIsoDate(s.substr(0, 10));
  auto clock = ParseClock(s.substr(11, 5));
  if (!date || !clock || (s.size() > 16 && s.substr(16) != ":00")) return std::nullopt;
  return MinutesAtMidnight(*date) + *clock;
}

std::string FormatIsoMinute(int64_t minutes) {
  int64_t day = minutes >= 0 ? minutes / 1440 : -((-minutes + 1439) / 1440);
  int rest = static_cast<int>(minutes - day * 1440);
  return FormatIsoDate(Date{static_cast<int32_t>(day)}) + "T" + FormatClock(rest);
}

std::string UtcNowIso() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace tsrl
