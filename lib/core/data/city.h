#pragma once
// The processed city folder (docs/formats.md §3): what `preprocess` writes and every later command
// reads.

#include <array>
#include <string>
#include <vector>

#include "core/config/config.h"

namespace tsrl {

struct CityOrder {
  std::string order_id;
  Date date;
  double release_min = 0, deadline_min = 0;  // minutes after local midnight of `date`
  LngLat stop;
  double x_m = 0, y_m = 0;  // planar, about the depot
  double od_km = 0;         // haversine depot -> stop
};

enum class DaySplit { kTrain, kVal, kTest };
const char* SplitName(DaySplit s);
// Accepts train/val/test (case-insensitive); throws UsageError otherwise.
DaySplit ParseSplit(const std::string& name);

struct CityDay {
  Date date;
  DaySplit split = DaySplit::kTrain;
  int orders = 0;
};

struct CityMeta {
  std::string city;
  bool synthetic = false;
  Bbox bbox;
  LngLat depot;
  std::string depot_source;  // "median_accept_gps" or "config"
  Date start_date, end_date;
  int64_t rows_read = 0, rows_kept = 0, rows_rejected = 0, rows_filtered = 0;
  int64_t orders_total = 0;
  double avg_od_km = 0;
  std::string source_file, source_sha256;
  std::string tsrl_version;
  std::vector<std::string> empty_days;
  // What WriteCity wrote, so every reader can tell a damaged or truncated folder (empty when
  // meta.yaml lacks these keys: such a folder is read with a warning, docs/formats.md §3.3).
  std::string orders_csv_sha256, days_csv_sha256;
  int64_t days_total = -1;
};

struct City {
  CityMeta meta;
  std::vector<CityDay> days;
  std::vector<CityOrder> orders;  // sorted by date, release, order_id

  // Orders of one day, in release order (a view into `orders`).
  std::vector<const CityOrder*> OrdersOn(Date date) const;
  std::vector<Date> DaysOf(DaySplit split) const;
};

// Chronological split of `n_days` days. When n_days differs from the configured total, every
// non-empty part gets one day and the rest is shared proportionally, so a 15-day file still gets
// all three splits.
std::array<int, 3> AllocateSplit(int n_days, const std::array<int, 3>& split);

// The paper's Table 1 for this city.
std::string FormatTable1(const CityMeta& meta);

// Writes orders.csv, days.csv and meta.yaml (with the row counts and SHA-256 of both CSVs).
void WriteCity(City city, const std::string& dir);
// Reads orders.csv, days.csv and meta.yaml; throws UsageError naming the file and line, or
// naming the file whose rows or checksum differ from what meta.yaml recorded.
City LoadCity(const std::string& dir);

}  // namespace tsrl
