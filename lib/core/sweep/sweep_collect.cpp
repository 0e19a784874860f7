#include "core/sweep/sweep_collect.h"

#include <fmt/format.h>

#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/interrupt.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

// The columns of eval's summary.csv a sweep row carries (docs/formats.md §6.2).
const std::vector<std::string> kSummaryColumns = {
    "city",         "method",        "uavs",
    "profit_mean",  "profit_std",    "delta_vs_best_baseline",
    "delta_ci_low", "delta_ci_high", "decision_ms",
    "days",         "seeds"};
// The columns over training runs (docs/methods.md §16): empty in a cell evaluated by a tsrl
// older than them.
const std::vector<std::string> kRunColumns = {"runs",           "train_std",     "profit_iqm",
                                              "p_improve",      "p_improve_low", "p_improve_high",
                                              "delta_interval", "train_share"};

std::string TableLine(std::string_view cell, std::string_view point, std::string_view method,
                      std::string_view uavs, std::string_view profit, std::string_view delta,
                      std::string_view runs, std::string_view train_share) {
  return fmt::format("{:<10} {:<40} {:<14} {:>4}  {:>10}  {:>9}  {:>4}  {:>11}\n", cell,
                     point.substr(0, 40), method, uavs, profit, delta, runs, train_share);
}

// summary.csv's train_share (a fraction, empty with one run a side) as the table shows it.
std::string ShareText(std::string_view field) {
  if (field.empty()) return "-";
  return FormatFixed(100 * std::stod(std::string(field)), 0) + " %";
}

}  // namespace

CollectResult CollectSweep(const SweepOptions& o) {
  CheckSweepFolder(o);
  CollectResult result;
  result.csv_path = JoinPath(o.out_dir, "sweep.csv");
  std::vector<std::string> header = {"cell"};
  header.insert(header.end(), o.spec.keys.begin(), o.spec.keys.end());
  const bool has_eval = o.spec.Has(StageKind::kEval);
  if (has_eval) {
    header.insert(header.end(), kSummaryColumns.begin(), kSummaryColumns.end());
    header.insert(header.end(), kRunColumns.begin(), kRunColumns.end());
  }
  std::string csv = CsvHeader(header);
  for (size_t i = 0; i < o.spec.points.size(); ++i) {
    if (i % 256 == 0) CheckInterrupt();
    const std::string summary = JoinPath(JoinPath(CellDir(o, i), "eval"), "summary.csv");
    if (RunStatus(CellDir(o, i)) != "complete" || (has_eval && !FileExists(summary))) {
      result.missing.push_back(i);
      continue;
    }
    CsvLine prefix;
    prefix.Add(CellName(i));
    for (const auto& entry : o.spec.points[i]) prefix.Add(entry.second);
    if (!has_eval) {
      csv += prefix.Finish();
      ++result.rows;
      continue;
    }
    CsvReader reader(summary);
    const std::vector<size_t> columns = ReadColumns(reader, kSummaryColumns, kRunColumns);
    while (reader.Next()) {
      CsvLine row = prefix;
      for (size_t c : columns) row.Add(c == kNoColumn ? std::string_view() : reader.field(c));
      csv += row.Finish();
      ++result.rows;
      // Runs and the training seed's share of Δ's variance: what more runs would narrow.
      const size_t runs = columns[kSummaryColumns.size()];
      const size_t share = columns[kSummaryColumns.size() + kRunColumns.size() - 1];
      result.table +=
          TableLine(CellName(i), PointText(o.spec.points[i]), reader.field(columns[1]),
                    reader.field(columns[2]), reader.field(columns[3]), reader.field(columns[5]),
                    runs == kNoColumn || reader.field(runs).empty() ? "1" : reader.field(runs),
                    share == kNoColumn ? "-" : ShareText(reader.field(share)));
    }
  }
  if (!result.table.empty())
    result.table =
        TableLine("cell", "point", "method", "uavs", "profit", "delta", "runs", "train share") +
        result.table;
  WriteFileAtomically(result.csv_path, csv);
  return result;
}

}  // namespace tsrl
