#include "core/data/lade.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/progress.h"
#include "core/util/rng.h"
#include "core/util/sha256.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

enum Column {
  kOrderId,
  kLng,
  kLat,
  kAcceptTime,
  kAcceptGpsLng,
  kAcceptGpsLat,
  kDeliveryTime,
  kDs,
  kNumColumns
};

bool Digits(std::string_view s, size_t pos, size_t n, int* out) {
  if (pos + n > s.size()) return false;
  int v = 0;
  for (size_t i = pos; i < pos + n; ++i) {
    char c = s[i];
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  *out = v;
  return true;
}

// The date with this month/day whose year puts it nearest `anchor`.
bool NearestDate(int month, int day, Date anchor, Date* out) {
  int ay, am, ad;
  YmdFromDate(anchor, &ay, &am, &ad);
  bool found = false;
  for (int y = ay - 1; y <= ay + 1; ++y) {
    if (!IsValidYmd(y, month, day)) continue;
    Date d = DateFromYmd(y, month, day);
    if (!found || std::abs(d - anchor) < std::abs(*out - anchor)) *out = d;
    found = true;
  }
  return found;
}

// NaN for missing ("", "nan", "NaN", "null").
double ParseCoordinate(std::string_view s, bool* ok) {
  s = Trim(s);
  if (s.empty() || s == "nan" || s == "NaN" || s == "null" || s == "NULL") {
    *ok = true;
    return kNaN;
  }
  auto v = ParseDouble(s);
  *ok = v.has_value();
  return v ? *v : kNaN;
}

}  // namespace

const std::vector<std::string>& LadeRequiredColumns() {
  static const std::vector<std::string> cols = {
      "order_id",       "lng",           "lat", "accept_time", "accept_gps_lng",
      "accept_gps_lat", "delivery_time", "ds"};
  return cols;
}

bool ParseLadeTime(std::string_view s, Date anchor, double* minutes) {
  s = Trim(s);
  int month, day, hour, minute, second = 0;
  if (s.size() < 11 || s[2] != '-' || s[5] != ' ' || s[8] != ':') return false;
  if (!Digits(s, 0, 2, &month) || !Digits(s, 3, 2, &day) || !Digits(s, 6, 2, &hour) ||
      !Digits(s, 9, 2, &minute))
    return false;
  if (s.size() == 14) {
    if (s[11] != ':' || !Digits(s, 12, 2, &second)) return false;
  } else if (s.size() != 11) {
    return false;
  }
  if (hour > 23 || minute > 59 || second > 59) return false;
  Date date;
  if (!NearestDate(month, day, anchor, &date)) return false;
  *minutes = (date - anchor) * 1440.0 + hour * 60 + minute + second / 60.0;
  return true;
}

bool ParseLadeDs(std::string_view s, Date start, Date end, Date* date) {
  s = Trim(s);
  if (s.size() < 3 || s.size() > 4) return false;
  int mmdd;
  if (!Digits(s, 0, s.size(), &mmdd)) return false;
  int month = mmdd / 100, day = mmdd % 100;
  Date mid{start.days + (end - start) / 2};
  return NearestDate(month, day, mid, date);
}

namespace {

// A kept row whose order_id an earlier kept row has is a duplicate: the first in file order
// stays, the later ones are rejected. Sorting (hash, position) pairs costs 16 bytes a row, far
// less than a hash set of the ids; equal hashes are confirmed on the ids themselves.
void RejectDuplicateIds(std::vector<LadeOrder>* orders, RowReport* report) {
  std::vector<std::pair<uint64_t, uint32_t>> keys(orders->size());
  for (size_t k = 0; k < orders->size(); ++k)
    keys[k] = {HashString((*orders)[k].order_id), static_cast<uint32_t>(k)};
  std::sort(keys.begin(), keys.end());
  std::vector<uint32_t> repeats;
  for (size_t a = 0; a < keys.size();) {
    size_t b = a + 1;
    while (b < keys.size() && keys[b].first == keys[a].first) ++b;
    for (size_t i = a + 1; i < b; ++i)  // positions ascend within a run: earlier rows first
      for (size_t j = a; j < i; ++j)
        if ((*orders)[keys[i].second].order_id == (*orders)[keys[j].second].order_id) {
          repeats.push_back(keys[i].second);
          break;
        }
    a = b;
  }
  if (repeats.empty()) return;
  std::sort(repeats.begin(), repeats.end());
  for (uint32_t k : repeats)
    report->Count(RowFate::kRejected, "duplicate_order_id", (*orders)[k].line);
  std::vector<bool> drop(orders->size(), false);
  for (uint32_t k : repeats) drop[k] = true;
  size_t out = 0;
  for (size_t k = 0; k < orders->size(); ++k) {
    if (drop[k]) continue;
    if (out != k) (*orders)[out] = std::move((*orders)[k]);
    ++out;
  }
  orders->resize(out);
}

}  // namespace

LadeReadResult ReadLade(const std::string& path, const Config& config, RowReport* report) {
  CsvReader csv(path);
  Sha256 hash;
  csv.set_byte_observer([&hash](const char* data, size_t n) { hash.Update(data, n); });
  LadeReadResult result;
  // Columns are found by name: extra or reordered columns are fine.
  const std::vector<size_t> index = RequireColumns(
      csv, LadeRequiredColumns(),
      " (a LaDe-D header has order_id,region_id,city,courier_id,lng,lat,aoi_id,aoi_type,"
      "accept_time,accept_gps_time,accept_gps_lng,accept_gps_lat,delivery_time,"
      "delivery_gps_time,delivery_gps_lng,delivery_gps_lat,ds)");
  const size_t max_index = *std::max_element(index.begin(), index.end());

  std::error_code size_error;
  int64_t file_mb = static_cast<int64_t>(std::filesystem::file_size(path, size_error) >> 20);
  Progress progress("preprocess: parsing", size_error ? 0 : file_mb, "MB");
  const Date start = config.city.start_date, end = config.city.end_date;
  const Bbox& bbox = config.city.bbox;
  while (csv.Next()) {
    if ((++result.rows_read & 0xFFFF) == 0)
      progress.Set(static_cast<int64_t>(csv.bytes_consumed() >> 20));
    const int64_t line = csv.line();
    auto reject = [&](const char* reason) { report->Count(RowFate::kRejected, reason, line); };
    if (csv.malformed()) {
      reject("malformed_csv");
      continue;
    }
    if (csv.size() <= max_index) {
      reject("too_few_fields");
      continue;
    }
    LadeOrder o;
    if (!ParseLadeDs(csv.field(index[kDs]), start, end, &o.date)) {
      reject("bad_ds");
      continue;
    }
    bool ok;
    o.stop.lng = ParseCoordinate(csv.field(index[kLng]), &ok);
    if (!ok || std::isnan(o.stop.lng)) {
      reject("bad_lng");
      continue;
    }
    o.stop.lat = ParseCoordinate(csv.field(index[kLat]), &ok);
    if (!ok || std::isnan(o.stop.lat)) {
      reject("bad_lat");
      continue;
    }
    if (!ParseLadeTime(csv.field(index[kAcceptTime]), o.date, &o.accept_min)) {
      reject("bad_accept_time");
      continue;
    }
    if (!ParseLadeTime(csv.field(index[kDeliveryTime]), o.date, &o.delivery_min)) {
      reject("bad_delivery_time");
      continue;
    }
    std::string_view id = Trim(csv.field(index[kOrderId]));
    if (id.empty()) {
      reject("missing_order_id");
      continue;
    }
    o.accept_gps.lng = ParseCoordinate(csv.field(index[kAcceptGpsLng]), &ok);
    bool ok_lat;
    o.accept_gps.lat = ParseCoordinate(csv.field(index[kAcceptGpsLat]), &ok_lat);
    if (!ok || !ok_lat) {
      reject("bad_accept_gps");
      continue;
    }
    if (o.date < start || o.date > end) {
      report->Count(RowFate::kFiltered, "outside_date_range", line);
      continue;
    }
    if (!bbox.Contains(o.stop)) {
      report->Count(RowFate::kFiltered, "outside_bbox", line);
      continue;
    }
    if (std::isnan(o.accept_gps.lng) || std::isnan(o.accept_gps.lat)) {
      o.accept_gps = {kNaN, kNaN};
      report->Count(RowFate::kNote, "missing_accept_gps", line);
    }
    if (o.accept_min < 0 || o.accept_min >= 1440)
      report->Count(RowFate::kNote, "accept_not_on_ds_day", line);
    o.order_id = std::string(id);
    o.line = line;
    result.orders.push_back(std::move(o));
  }
  progress.Set(static_cast<int64_t>(csv.bytes_consumed() >> 20));
  progress.Finish();
  RejectDuplicateIds(&result.orders, report);
  result.sha256 = hash.HexDigest();
  return result;
}

}  // namespace tsrl
