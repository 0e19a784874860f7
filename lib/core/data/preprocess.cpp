#include "core/data/preprocess.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "core/data/lade.h"
#include "core/data/synthetic.h"
#include "core/util/atomic_file.h"
#include "core/util/build_info.h"
#include "core/util/error.h"
#include "core/util/log.h"
#include "core/util/rng.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

double Median(std::vector<double> v) {
  size_t n = v.size(), mid = n / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  double upper = v[mid];
  if (n % 2) return upper;
  return (*std::max_element(v.begin(), v.begin() + mid) + upper) / 2;
}

// Keeps a seeded uniform subset of `cap` orders per day (docs/deviations.md §1.1).
void DownSample(std::vector<LadeOrder>* orders, int cap, uint64_t seed, RowReport* report) {
  if (cap <= 0) return;
  std::stable_sort(orders->begin(), orders->end(),
                   [](const LadeOrder& a, const LadeOrder& b) { return a.date < b.date; });
  std::vector<LadeOrder> kept;
  kept.reserve(orders->size());
  for (size_t begin = 0; begin < orders->size();) {
    size_t end = begin;
    while (end < orders->size() && (*orders)[end].date == (*orders)[begin].date) ++end;
    size_t n = end - begin;
    std::vector<size_t> pick(n);
    for (size_t i = 0; i < n; ++i) pick[i] = begin + i;
    if (n > static_cast<size_t>(cap)) {
      Rng rng(DeriveSeed(seed, {HashString("downsample"), uint64_t((*orders)[begin].date.days)}));
      for (size_t i = 0; i < static_cast<size_t>(cap); ++i)
        std::swap(pick[i], pick[i + rng.UniformInt(n - i)]);
      for (size_t i = cap; i < n; ++i)
        report->Count(RowFate::kFiltered, "downsampled", (*orders)[pick[i]].line);
      pick.resize(cap);
      std::sort(pick.begin(), pick.end());
    }
    for (size_t i : pick) kept.push_back(std::move((*orders)[i]));
    begin = end;
  }
  *orders = std::move(kept);
}

}  // namespace

City BuildCity(LadeReadResult&& rows, const Config& config, int cap, RowReport* report,
               std::string* split_note) {
  std::vector<LadeOrder>& kept = rows.orders;
  DownSample(&kept, cap, config.data.seed, report);

  City city;
  CityMeta& meta = city.meta;
  meta.city = config.city.name;
  meta.bbox = config.city.bbox;
  meta.start_date = config.city.start_date;
  meta.end_date = config.city.end_date;
  if (config.city.depot) {
    meta.depot = *config.city.depot;
    meta.depot_source = "config";
  } else {
    std::vector<double> lngs, lats;
    for (const auto& o : kept)
      if (!std::isnan(o.accept_gps.lng)) {
        lngs.push_back(o.accept_gps.lng);
        lats.push_back(o.accept_gps.lat);
      }
    if (lngs.empty())
      throw UsageError(
          "no kept order has an accept GPS to place the depot; set city.depot=[lng, lat]");
    meta.depot = {Median(lngs), Median(lats)};
    meta.depot_source = "median_accept_gps";
  }

  Projection proj(meta.depot);
  double od_sum = 0;
  city.orders.reserve(kept.size());
  for (auto& o : kept) {
    CityOrder c;
    c.order_id = std::move(o.order_id);
    c.date = o.date;
    c.release_min = o.accept_min;
    double window = o.delivery_min - o.accept_min;
    if (window < config.orders.min_window_min) {
      report->Count(RowFate::kAdjusted, "deadline_window_raised_to_min", o.line);
      window = config.orders.min_window_min;
    } else if (window > config.orders.max_window_min) {
      report->Count(RowFate::kAdjusted, "deadline_window_cut_to_max", o.line);
      window = config.orders.max_window_min;
    }
    c.deadline_min = o.accept_min + window;
    c.stop = o.stop;
    proj.ToXY(o.stop, &c.x_m, &c.y_m);
    c.od_km = HaversineM(meta.depot, o.stop) / 1000;
    od_sum += c.od_km;
    city.orders.push_back(std::move(c));
  }
  std::sort(city.orders.begin(), city.orders.end(), [](const CityOrder& a, const CityOrder& b) {
    if (a.date != b.date) return a.date < b.date;
    if (a.release_min != b.release_min) return a.release_min < b.release_min;
    return a.order_id < b.order_id;
  });

  int n_days = config.city.end_date - config.city.start_date + 1;
  std::array<int, 3> parts = AllocateSplit(n_days, config.data.split);
  if (parts != config.data.split)
    *split_note =
        "the data has " + std::to_string(n_days) + " days, not " +
        std::to_string(config.data.split[0] + config.data.split[1] + config.data.split[2]) +
        " (data.split): split scaled to " + std::to_string(parts[0]) + "/" +
        std::to_string(parts[1]) + "/" + std::to_string(parts[2]);
  size_t next = 0;
  for (int i = 0; i < n_days; ++i) {
    CityDay day;
    day.date = config.city.start_date + i;
    day.split = i < parts[0]              ? DaySplit::kTrain
                : i < parts[0] + parts[1] ? DaySplit::kVal
                                          : DaySplit::kTest;
    while (next < city.orders.size() && city.orders[next].date == day.date) {
      ++day.orders;
      ++next;
    }
    if (day.orders == 0) meta.empty_days.push_back(FormatIsoDate(day.date));
    city.days.push_back(day);
  }
  meta.orders_total = static_cast<int64_t>(city.orders.size());
  meta.avg_od_km = city.orders.empty() ? 0 : od_sum / city.orders.size();
  meta.tsrl_version = TsrlVersion();
  return city;
}

PreprocessResult RunPreprocess(const PreprocessOptions& opt) {
  auto t0 = std::chrono::steady_clock::now();
  if (opt.synthetic == !opt.lade_path.empty())
    throw UsageError("preprocess needs exactly one of --lade FILE or --synthetic");
  if (opt.out_dir.empty()) throw UsageError("preprocess needs --out DIR");
  if (!opt.synthetic) {
    if (!FileExists(opt.lade_path)) throw UsageError("--lade: '" + opt.lade_path + "' not found");
    RejectDirectory(opt.lade_path);
  }
  const Config& config = opt.config;
  RunInfo run = opt.run;
  run.seeds["data.seed"] = std::to_string(config.data.seed);
  RunFolder folder(opt.out_dir, config, run, RunFolderOptions::Staged());

  std::string source = opt.lade_path;
  int cap = config.data.orders_per_day;
  if (opt.synthetic) {
    source = folder.Path("synthetic_lade.csv");
    log::Info("generating synthetic {} ({} orders/day, {:.2f} km mean O-D)", config.city.name,
              config.data.orders_per_day, config.data.avg_od_km);
    WriteSyntheticLade(config, source);
    cap = 0;  // for synthetic days orders_per_day is the Poisson mean, not a cap
  }

  PreprocessResult result;
  log::Info("reading {}", source);
  LadeReadResult rows = ReadLade(source, config, &result.report);
  int64_t rows_read = rows.rows_read;
  std::string sha = rows.sha256;
  if (rows.orders.empty()) {
    WriteFileAtomically(folder.Path("preprocess_report.csv"), result.report.ToCsv());
    log::Info("{}", Trim(result.report.Summary(rows_read, 0)));
    throw UsageError(source + ": no order kept out of " + std::to_string(rows_read) +
                     " rows (reasons above and in " +
                     JoinPath(opt.out_dir, "last-failed-run/preprocess_report.csv") +
                     "; check city.start_date/end_date and city.bbox)");
  }
  City city = BuildCity(std::move(rows), config, cap, &result.report, &result.split_note);

  CityMeta& meta = city.meta;
  meta.synthetic = opt.synthetic;
  meta.rows_read = rows_read;
  meta.rows_kept = meta.orders_total;
  meta.rows_rejected = result.report.Total(RowFate::kRejected);
  meta.rows_filtered = result.report.Total(RowFate::kFiltered);
  meta.source_file = std::filesystem::path(source).filename().string();
  meta.source_sha256 = sha;
  if (meta.rows_kept + meta.rows_rejected + meta.rows_filtered != rows_read)
    throw RuntimeError("row accounting does not add up (internal error): read " +
                       std::to_string(rows_read) + ", kept " + std::to_string(meta.rows_kept) +
                       ", rejected " + std::to_string(meta.rows_rejected) + ", filtered " +
                       std::to_string(meta.rows_filtered));

  WriteCity(city, folder.work_dir());
  WriteFileAtomically(folder.Path("preprocess_report.csv"), result.report.ToCsv());
  log::Info("{}", Trim(result.report.Summary(rows_read, meta.rows_kept)));
  if (!result.split_note.empty()) log::Info("note: {}", result.split_note);
  if (!meta.empty_days.empty())
    log::Info("note: {} day(s) have no kept orders (listed in meta.yaml)", meta.empty_days.size());
  if (!config.city.bbox.Contains(meta.depot))
    log::Warn("the depot ({:.5f}, {:.5f}) lies outside city.bbox", meta.depot.lng, meta.depot.lat);

  result.meta = meta;
  result.table1 = FormatTable1(meta);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  folder.Complete({{"rows_read", std::to_string(rows_read)},
                   {"rows_kept", std::to_string(meta.rows_kept)},
                   {"source_sha256", sha}});
  return result;
}

}  // namespace tsrl
