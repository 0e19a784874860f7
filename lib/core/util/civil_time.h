#pragma once
// Calendar dates and clock times without time zones: every time in tsrl is local time of the
// city (Asia/Shanghai has no DST), counted in minutes. The calendar arithmetic is std::chrono's
// (year_month_day, sys_days); parsing and formatting are written out here because GCC 12's
// libstdc++ has neither chrono::parse nor chrono formatting (<format>).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace tsrl {

// A calendar day as days since 1970-01-01.
struct Date {
  int32_t days = 0;
  auto operator<=>(const Date&) const = default;
  Date operator+(int n) const { return Date{days + n}; }
  int operator-(const Date& o) const { return days - o.days; }
};

// Years -32767..32767 (std::chrono::year); DateFromYmd expects IsValidYmd to hold.
Date DateFromYmd(int year, int month, int day);
void YmdFromDate(Date d, int* year, int* month, int* day);
bool IsValidYmd(int year, int month, int day);

// "YYYY-MM-DD".
std::optional<Date> ParseIsoDate(std::string_view s);
std::string FormatIsoDate(Date d);    // 2022-05-01
std::string FormatSlashDate(Date d);  // 2022/05/01 (the paper's Table 1)

// "HH:MM" -> minutes after midnight (00:00..24:00).
std::optional<int> ParseClock(std::string_view s);
std::string FormatClock(int minutes);

// "YYYY-MM-DDTHH:MM" (Open-Meteo's hourly labels) -> minutes since 1970-01-01 00:00 local.
std::optional<int64_t> ParseIsoMinute(std::string_view s);
std::string FormatIsoMinute(int64_t minutes);

inline int64_t MinutesAtMidnight(Date d) { return int64_t{d.days} * 1440; }

// The wall clock now, UTC, as "YYYY-MM-DDTHH:MM:SSZ" (manifests, lock files).
std::string UtcNowIso();

}  // namespace tsrl
