#include "core/data/city.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>

#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/log.h"
#include "core/util/sha256.h"
#include "core/util/strings.h"

namespace tsrl {

const char* SplitName(DaySplit s) {
  switch (s) {
    case DaySplit::kTrain:
      return "train";
    case DaySplit::kVal:
      return "val";
    case DaySplit::kTest:
      return "test";
  }
  return "?";
}

DaySplit ParseSplit(const std::string& name) {
  std::string n = ToLower(name);
  if (n == "train") return DaySplit::kTrain;
  if (n == "val") return DaySplit::kVal;
  if (n == "test") return DaySplit::kTest;
  throw UsageError("unknown split '" + name + "' (allowed: train, val, test)");
}

std::vector<const CityOrder*> City::OrdersOn(Date date) const {
  std::vector<const CityOrder*> out;
  auto lo = std::lower_bound(orders.begin(), orders.end(), date,
                             [](const CityOrder& o, Date d) { return o.date < d; });
  for (auto it = lo; it != orders.end() && it->date == date; ++it) out.push_back(&*it);
  return out;
}

std::vector<Date> City::DaysOf(DaySplit split) const {
  std::vector<Date> out;
  for (const auto& d : days)
    if (d.split == split) out.push_back(d.date);
  return out;
}

std::array<int, 3> AllocateSplit(int n_days, const std::array<int, 3>& split) {
  int total = split[0] + split[1] + split[2];
  if (total == n_days) return split;
  // One day for every non-empty part first (so short files still have val and test days), then
  // the rest proportionally by largest remainder.
  std::array<int, 3> out{};
  int nonzero = (split[0] > 0) + (split[1] > 0) + (split[2] > 0);
  if (n_days >= nonzero)
    for (int i = 0; i < 3; ++i) out[i] = split[i] > 0 ? 1 : 0;
  int rest = n_days - out[0] - out[1] - out[2];
  std::array<double, 3> remainder{};
  int used = 0;
  for (int i = 0; i < 3; ++i) {
    double share = double(rest) * split[i] / total;
    int whole = static_cast<int>(share);
    out[i] += whole;
    used += whole;
    remainder[i] = share - whole;
  }
  while (used < rest) {
    int best = 0;
    for (int i = 1; i < 3; ++i)
      if (remainder[i] > remainder[best]) best = i;
    ++out[best];
    remainder[best] = -1;
    ++used;
  }
  return out;
}

std::string FormatTable1(const CityMeta& m) {
  return fmt::format(
      "Table 1: {}{}\n"
      "  {:<20} {}-{}\n"
      "  {:<20} [{:.2f}°N, {:.2f}°N]-[{:.2f}°E, {:.2f}°E]\n"
      "  {:<20} {}\n"
      "  {:<20} {:.2f}km\n",
      m.city, m.synthetic ? " (synthetic)" : "", "Time Span", FormatSlashDate(m.start_date),
      FormatSlashDate(m.end_date), "Spatial Range", m.bbox.lat_min, m.bbox.lat_max, m.bbox.lng_min,
      m.bbox.lng_max, "Total Orders", m.orders_total, "Aver O-D Distance", m.avg_od_km);
}

namespace {

std::string MetaYaml(const CityMeta& m) {
  // Numbers as their shortest round-trip text; strings double-quoted with YAML's escapes, so a
  // city name holding quotes or backslashes reads back.
  auto number = [](double v) { return FormatDouble(v); };
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "city" << YAML::Value << YAML::DoubleQuoted << m.city;
  y << YAML::Key << "synthetic" << YAML::Value << m.synthetic;
  y << YAML::Key << "bbox" << YAML::Value << YAML::Flow << YAML::BeginSeq << number(m.bbox.lat_min)
    << number(m.bbox.lat_max) << number(m.bbox.lng_min) << number(m.bbox.lng_max) << YAML::EndSeq
    << YAML::Comment("lat_min, lat_max, lng_min, lng_max");
  y << YAML::Key << "depot" << YAML::Value << YAML::Flow << YAML::BeginSeq << number(m.depot.lng)
    << number(m.depot.lat) << YAML::EndSeq << YAML::Comment("lng, lat");
  y << YAML::Key << "depot_source" << YAML::Value << m.depot_source;
  y << YAML::Key << "start_date" << YAML::Value << FormatIsoDate(m.start_date);
  y << YAML::Key << "end_date" << YAML::Value << FormatIsoDate(m.end_date);
  y << YAML::Key << "rows_read" << YAML::Value << m.rows_read;
  y << YAML::Key << "rows_kept" << YAML::Value << m.rows_kept;
  y << YAML::Key << "rows_rejected" << YAML::Value << m.rows_rejected;
  y << YAML::Key << "rows_filtered" << YAML::Value << m.rows_filtered;
  y << YAML::Key << "orders_total" << YAML::Value << m.orders_total;
  y << YAML::Key << "avg_od_km" << YAML::Value << number(m.avg_od_km);
  y << YAML::Key << "source_file" << YAML::Value << YAML::DoubleQuoted << m.source_file;
  y << YAML::Key << "source_sha256" << YAML::Value << m.source_sha256;
  y << YAML::Key << "tsrl_version" << YAML::Value << YAML::DoubleQuoted << m.tsrl_version;
  y << YAML::Key << "empty_days" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& d : m.empty_days) y << d;
  y << YAML::EndSeq;
  // What the folder's files hold, checked by every command that reads them.
  y << YAML::Key << "days_total" << YAML::Value << m.days_total;
  y << YAML::Key << "orders_csv_sha256" << YAML::Value << m.orders_csv_sha256;
  y << YAML::Key << "days_csv_sha256" << YAML::Value << m.days_csv_sha256;
  y << YAML::EndMap;
  return std::string(y.c_str()) + "\n";
}

[[noreturn]] void BadFile(const std::string& path, int64_t line, const std::string& what) {
  throw UsageError(path + ":" + std::to_string(line) + ": " + what);
}

double NumberField(CsvReader& csv, size_t i, const char* name) {
  auto v = ParseDouble(csv.field(i));
  if (!v)
    BadFile(csv.path(), csv.line(),
            std::string("bad ") + name + " '" + std::string(csv.field(i)) + "'");
  return *v;
}

Date DateField(CsvReader& csv, size_t i) {
  auto d = ParseIsoDate(csv.field(i));
  if (!d) BadFile(csv.path(), csv.line(), "bad date '" + std::string(csv.field(i)) + "'");
  return *d;
}

}  // namespace

void WriteCity(City city, const std::string& dir) {
  EnsureDirectory(dir);
  Sha256 orders_hash;
  {
    AtomicFileWriter out(JoinPath(dir, "orders.csv"));
    auto write = [&](std::string_view data) {
      orders_hash.Update(data);
      out.Write(data);
    };
    write(CsvHeader(
        {"order_id", "date", "release_min", "deadline_min", "lng", "lat", "x_m", "y_m", "od_km"}));
    std::string chunk;
    for (const auto& o : city.orders) {
      chunk += CsvLine()
                   .Add(o.order_id)
                   .Add(FormatIsoDate(o.date))
                   .Add(o.release_min)
                   .Add(o.deadline_min)
                   .Add(o.stop.lng)
                   .Add(o.stop.lat)
                   .AddFixed(o.x_m, 2)
                   .AddFixed(o.y_m, 2)
                   .AddFixed(o.od_km, 4)
                   .Finish();
      if (chunk.size() > (1 << 20)) {
        write(chunk);
        chunk.clear();
      }
    }
    write(chunk);
    out.Commit();
  }
  std::string days = CsvHeader({"date", "split", "orders"});
  for (const auto& d : city.days)
    days += CsvLine().Add(FormatIsoDate(d.date)).Add(SplitName(d.split)).Add(d.orders).Finish();
  WriteFileAtomically(JoinPath(dir, "days.csv"), days);
  city.meta.orders_total = static_cast<int64_t>(city.orders.size());
  city.meta.days_total = static_cast<int64_t>(city.days.size());
  city.meta.orders_csv_sha256 = orders_hash.HexDigest();
  city.meta.days_csv_sha256 = Sha256Hex(days);
  WriteFileAtomically(JoinPath(dir, "meta.yaml"), MetaYaml(city.meta));
}

City LoadCity(const std::string& dir) {
  City city;
  std::string meta_path = JoinPath(dir, "meta.yaml");
  if (!FileExists(meta_path))
    throw UsageError("'" + dir +
                     "' is not a city folder (no meta.yaml); run tsrl preprocess first");
  try {
    YAML::Node m = YAML::LoadFile(meta_path);
    CityMeta& meta = city.meta;
    meta.city = m["city"].as<std::string>();
    meta.synthetic = m["synthetic"].as<bool>();
    auto b = m["bbox"].as<std::vector<double>>();
    if (b.size() != 4) throw UsageError(meta_path + ": bbox must have 4 numbers");
    meta.bbox = {b[0], b[1], b[2], b[3]};
    auto d = m["depot"].as<std::vector<double>>();
    if (d.size() != 2) throw UsageError(meta_path + ": depot must be [lng, lat]");
    meta.depot = {d[0], d[1]};
    meta.depot_source = m["depot_source"].as<std::string>("");
    meta.start_date = *ParseIsoDate(m["start_date"].as<std::string>());
    meta.end_date = *ParseIsoDate(m["end_date"].as<std::string>());
    meta.orders_total = m["orders_total"].as<int64_t>();
    meta.avg_od_km = m["avg_od_km"].as<double>();
    meta.source_file = m["source_file"].as<std::string>("");
    meta.source_sha256 = m["source_sha256"].as<std::string>("");
    meta.days_total = m["days_total"] ? m["days_total"].as<int64_t>() : -1;
    meta.orders_csv_sha256 = m["orders_csv_sha256"].as<std::string>("");
    meta.days_csv_sha256 = m["days_csv_sha256"].as<std::string>("");
  } catch (const YAML::Exception& e) {
    throw UsageError(meta_path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }

  const bool checked = !city.meta.orders_csv_sha256.empty();
  if (!checked)
    log::Warn(
        "{} has no checksums in meta.yaml (written by an older tsrl): damage to its files "
        "cannot be detected; rerun tsrl preprocess to add them",
        meta_path);
  Sha256 days_hash, orders_hash;
  CsvReader days(JoinPath(dir, "days.csv"));
  days.set_byte_observer([&days_hash](const char* data, size_t n) { days_hash.Update(data, n); });
  auto di = RequireColumns(days, {"date", "split", "orders"});
  while (days.Next()) {
    CityDay day;
    day.date = DateField(days, di[0]);
    try {
      day.split = ParseSplit(std::string(days.field(di[1])));
    } catch (const UsageError& e) {
      BadFile(days.path(), days.line(), e.what());
    }
    day.orders = static_cast<int>(NumberField(days, di[2], "orders"));
    city.days.push_back(day);
  }

  CsvReader orders(JoinPath(dir, "orders.csv"));
  orders.set_byte_observer(
      [&orders_hash](const char* data, size_t n) { orders_hash.Update(data, n); });
  auto oi = RequireColumns(orders, {"order_id", "date", "release_min", "deadline_min", "lng", "lat",
                                    "x_m", "y_m", "od_km"});
  while (orders.Next()) {
    CityOrder o;
    o.order_id = std::string(orders.field(oi[0]));
    o.date = DateField(orders, oi[1]);
    o.release_min = NumberField(orders, oi[2], "release_min");
    o.deadline_min = NumberField(orders, oi[3], "deadline_min");
    o.stop = {NumberField(orders, oi[4], "lng"), NumberField(orders, oi[5], "lat")};
    o.x_m = NumberField(orders, oi[6], "x_m");
    o.y_m = NumberField(orders, oi[7], "y_m");
    o.od_km = NumberField(orders, oi[8], "od_km");
    city.orders.push_back(std::move(o));
  }
  std::stable_sort(city.orders.begin(), city.orders.end(),
                   [](const CityOrder& a, const CityOrder& b) {
                     if (a.date != b.date) return a.date < b.date;
                     return a.release_min < b.release_min;
                   });
  if (checked) {
    auto verify = [&](const std::string& file, int64_t rows, int64_t expected_rows,
                      const std::string& sha, const std::string& expected_sha) {
      const std::string path = JoinPath(dir, file);
      if (rows != expected_rows)
        throw UsageError(path + " has " + std::to_string(rows) + " rows, " + meta_path +
                         " recorded " + std::to_string(expected_rows) +
                         ": the file was changed or truncated; rerun tsrl preprocess");
      if (sha != expected_sha)
        throw UsageError(path + " does not match the SHA-256 " + meta_path +
                         " recorded: the file was changed; rerun tsrl preprocess");
    };
    verify("days.csv", static_cast<int64_t>(city.days.size()), city.meta.days_total,
           days_hash.HexDigest(), city.meta.days_csv_sha256);
    verify("orders.csv", static_cast<int64_t>(city.orders.size()), city.meta.orders_total,
           orders_hash.HexDigest(), city.meta.orders_csv_sha256);
  }
  log::Debug("read {}: {} orders on {} days", dir, city.orders.size(), city.days.size());
  return city;
}

}  // namespace tsrl
