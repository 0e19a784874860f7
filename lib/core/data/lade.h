#pragma once
// Streaming reader of LaDe-D delivery CSVs (docs/formats.md §2).
//
// Columns are found by header name, so extra trailing columns are fine and a missing required
// column is a UsageError naming it. Every data row ends up either in the returned vector or
// counted in the RowReport under one reason.

#include <cstdint>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/data/report.h"

namespace tsrl {

// One LaDe-D row that passed parsing and the date/bbox filters.
struct LadeOrder {
  std::string order_id;
  Date date;                // from ds
  double accept_min = 0;    // minutes after local midnight of `date` (may be < 0 or > 1440)
  double delivery_min = 0;  // same clock
  LngLat stop;
  LngLat accept_gps;  // NaN when missing
  int64_t line = 0;
};

struct LadeReadResult {
  std::vector<LadeOrder> orders;
  int64_t rows_read = 0;  // data rows (header excluded)
  std::string sha256;     // of the whole file
};

// The columns tsrl needs; the others are ignored.
const std::vector<std::string>& LadeRequiredColumns();

// Reads `path`, keeping rows whose ds lies in [city.start_date, city.end_date] and whose stop
// lies in city.bbox.
LadeReadResult ReadLade(const std::string& path, const Config& config, RowReport* report);

// Parses LaDe's "MM-DD HH:MM:SS" (seconds optional) as minutes after midnight of `anchor`,
// choosing the year that puts the date nearest the anchor (LaDe has no year).
bool ParseLadeTime(std::string_view text, Date anchor, double* minutes);
// Parses ds ("0925" or "925") into a date of the year that puts it inside or nearest
// [start, end].
bool ParseLadeDs(std::string_view text, Date start, Date end, Date* date);

}  // namespace tsrl
