#include "core/util/civil_time.h"

#include <fmt/format.h>

#include <chrono>

#include "core/util/strings.h"

namespace tsrl {

namespace chrono = std::chrono;

namespace {

Date DateOf(chrono::sys_days day) {
  return Date{static_cast<int32_t>(day.time_since_epoch().count())};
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
  // For a day past the month's end (30 February) sys_days counts on into the next month; callers
  // check IsValidYmd first.
  const chrono::year_month_day ymd{chrono::year{year}, chrono::month{static_cast<unsigned>(month)},
                                   chrono::day{static_cast<unsigned>(day)}};
  return DateOf(chrono::sys_days{ymd});
}

void YmdFromDate(Date date, int* year, int* month, int* day) {
  const chrono::year_month_day ymd{chrono::sys_days{chrono::days{date.days}}};
  *year = static_cast<int>(ymd.year());
  *month = static_cast<int>(static_cast<unsigned>(ymd.month()));
  *day = static_cast<int>(static_cast<unsigned>(ymd.day()));
}

bool IsValidYmd(int year, int month, int day) {
  // chrono::month and chrono::day hold only small unsigned values: range-check before building.
  if (month < 1 || month > 12 || day < 1 || day > 31) return false;
  return chrono::year_month_day{chrono::year{year}, chrono::month{static_cast<unsigned>(month)},
                                chrono::day{static_cast<unsigned>(day)}}
      .ok();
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

namespace {

std::string FormatDate(Date date, char sep) {
  int y, m, d;
  YmdFromDate(date, &y, &m, &d);
  return fmt::format("{:04d}{}{:02d}{}{:02d}", y, sep, m, sep, d);
}

}  // namespace

std::string FormatIsoDate(Date date) { return FormatDate(date, '-'); }

std::string FormatSlashDate(Date date) { return FormatDate(date, '/'); }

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
  return fmt::format("{:02d}:{:02d}", minutes / 60, minutes % 60);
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
  const chrono::minutes since_epoch{minutes};
  const chrono::days day = chrono::floor<chrono::days>(since_epoch);
  const int rest = static_cast<int>((since_epoch - day).count());
  return FormatIsoDate(DateOf(chrono::sys_days{day})) + "T" + FormatClock(rest);
}

std::string UtcNowIso() {
  const auto now = chrono::floor<chrono::seconds>(chrono::system_clock::now());
  const chrono::sys_days today = chrono::floor<chrono::days>(now);
  const chrono::hh_mm_ss time{now - today};
  return fmt::format("{}T{:02d}:{:02d}:{:02d}Z", FormatIsoDate(DateOf(today)), time.hours().count(),
                     time.minutes().count(), time.seconds().count());
}

}  // namespace tsrl
