#include "core/sweep/sweep_collect.h"

#include <fmt/format.h>

#include <cmath>
#include <optional>

#include "core/config/config.h"
#include "core/eval/over_runs.h"
#include "core/eval/run_results.h"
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
// J over the upper bound, and each row against the fixed reference (SFG) at its own speed:
// what the headroom map reads; empty in a cell evaluated by a tsrl older than them.
const std::vector<std::string> kReferenceColumns = {
    "profit_over_ub",     "speed",           "reference",
    "delta_vs_reference", "reference_ci_low", "reference_ci_high"};
// Each row against the same method and fleet size in the base cell (docs/formats.md §12.1).
const std::vector<std::string> kBaseCellColumns = {"base_cell",           "delta_vs_base_cell",
                                                   "base_cell_ci_low",    "base_cell_ci_high",
                                                   "base_cell_p_improve", "base_cell_train_share"};

std::string TableLine(std::string_view cell, std::string_view point, std::string_view method,
                      std::string_view uavs, std::string_view profit, std::string_view delta,
                      std::string_view runs, std::string_view train_share,
                      std::string_view vs_base) {
  return fmt::format("{:<10} {:<40} {:<14} {:>4}  {:>10}  {:>9}  {:>4}  {:>11}  {}\n", cell,
                     point.substr(0, 40), method, uavs, profit, delta, runs, train_share, vs_base);
}

// summary.csv's train_share (a fraction, empty with one run a side) as the table shows it.
std::string ShareText(std::string_view field) {
  return field.empty() ? "-" : TrainShareText(std::stod(std::string(field)));
}

// The cell that runs the spec's own config: every grid value of its point is what the config
// has anyway. None when no point matches, or when a grid key is a stage flag (a different
// evaluation, not a different config).
std::optional<size_t> BaseCell(const SweepSpec& spec) {
  const Config base = CellConfig(spec, {});
  for (size_t i = 0; i < spec.points.size(); ++i) {
    if (i % 64 == 0) CheckInterrupt();
    const std::vector<std::string> sets = PointSets(spec.points[i]);
    if (sets.size() != spec.points[i].size()) return std::nullopt;
    // Compared as the config resolves them, so that 2.0e-4 and 0.0002 are the same value.
    const Config cell = ApplySets(base, sets);
    bool same = true;
    for (const auto& entry : spec.points[i])
      same = same && ConfigValueText(cell, entry.first) == ConfigValueText(base, entry.first);
    if (same) return i;
  }
  return std::nullopt;
}

// A file of a cell's evaluation: summary.csv, results.csv.
std::string EvalFile(const SweepOptions& o, size_t cell, const char* name) {
  return JoinPath(JoinPath(CellDir(o, cell), "eval"), name);
}

// A cell's per-episode results; a file that cannot be read leaves its rows without a Δ against
// the base cell and says why in `problems` (sweep.csv keeps the rows its summary.csv gives).
bool ReadCellResults(const SweepOptions& o, size_t cell, MethodResults* out,
                     std::vector<std::string>* problems) {
  try {
    *out = ReadRunResults(EvalFile(o, cell, "results.csv")).methods;
    return true;
  } catch (const std::runtime_error& e) {
    problems->push_back(e.what());
    return false;
  }
}

// A row's comparison with the base cell: b (this cell's runs) against a (the base cell's), on
// the episodes both played. Run r of both sides is drawn together when they share their
// training seeds (a cell's seed-s run starts from the base cell's seed-s initialisation and
// clone; only the grid's values differ: common random numbers), or when the spec trains nothing
// and every cell flies the same models; otherwise each side's runs are drawn on their own.
struct BaseComparison {
  bool compared = false;
  RunsComparison c;
};

bool SameRunKeys(const RunResults& a, const RunResults& b) {
  if (a.size() != b.size()) return false;
  for (auto i = a.begin(), j = b.begin(); i != a.end(); ++i, ++j)
    if (i->first != j->first) return false;
  return true;
}

BaseComparison CompareWithBase(const RunResults* base, const RunResults* cell,
                               const BootstrapOptions& bootstrap, bool same_models) {
  BaseComparison out;
  if (base == nullptr || cell == nullptr) return out;
  const std::vector<Episode> episodes = SharedEpisodes(*base, *cell);
  if (episodes.empty()) return out;
  const RunProfits a = OnEpisodes(*base, episodes, "the base cell", "both");
  const RunProfits b = OnEpisodes(*cell, episodes, "the cell", "both");
  const bool paired = SameRunKeys(*base, *cell) || (same_models && a.size() == b.size());
  out.c = CompareRuns(a, b, bootstrap, paired ? RunPairing::kSameRuns : RunPairing::kIndependent);
  out.compared = true;
  return out;
}

const RunResults* Find(const MethodResults& results, std::string_view method,
                       std::string_view uavs) {
  const auto it = results.find({std::string(method), int(ParseInt(uavs).value_or(0))});
  return it == results.end() ? nullptr : &it->second;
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
    header.insert(header.end(), kReferenceColumns.begin(), kReferenceColumns.end());
    header.insert(header.end(), kBaseCellColumns.begin(), kBaseCellColumns.end());
  }
  const auto complete = [&](size_t i) {
    return RunStatus(CellDir(o, i)) == "complete" &&
           (!has_eval || FileExists(EvalFile(o, i, "summary.csv")));
  };
  // The base cell's runs, read once; its rows are what every other cell's are compared with.
  const std::optional<size_t> base_cell = has_eval ? BaseCell(o.spec) : std::nullopt;
  if (base_cell) result.base_cell = CellName(*base_cell);
  const size_t base = base_cell.value_or(0);
  MethodResults base_results;
  const bool has_base =
      base_cell && complete(base) && ReadCellResults(o, base, &base_results, &result.problems);
  BootstrapOptions bootstrap;
  if (has_base) {
    const StatsConfig stats = CellConfig(o.spec, o.spec.points[base]).stats;
    bootstrap = {stats.bootstrap_reps, stats.bootstrap_seed};
  }
  const bool same_models = !o.spec.Has(StageKind::kTrainHigh);
  std::string csv = CsvHeader(header);
  for (size_t i = 0; i < o.spec.points.size(); ++i) {
    CheckInterrupt();  // each cell reads its results and bootstraps every row
    if (!complete(i)) {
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
    MethodResults cell_results;
    if (has_base && i != base) ReadCellResults(o, i, &cell_results, &result.problems);
    CsvReader reader(EvalFile(o, i, "summary.csv"));
    std::vector<std::string> optional = kRunColumns;
    optional.insert(optional.end(), kReferenceColumns.begin(), kReferenceColumns.end());
    const std::vector<size_t> columns = ReadColumns(reader, kSummaryColumns, optional);
    while (reader.Next()) {
      CsvLine row = prefix;
      for (size_t c : columns) row.Add(c == kNoColumn ? std::string_view() : reader.field(c));
      const std::string_view method = reader.field(columns[1]), uavs = reader.field(columns[2]);
      std::string vs_base = "-";
      row.Add(has_base ? CellName(base) : "");
      BaseComparison b;
      if (has_base && i != base)
        b = CompareWithBase(Find(base_results, method, uavs), Find(cell_results, method, uavs),
                            bootstrap, same_models);
      if (b.compared) {
        row.AddFixed(b.c.delta.relative(), 6)
            .AddFixed(b.c.delta.relative_low(), 6)
            .AddFixed(b.c.delta.relative_high(), 6)
            .AddFixed(b.c.p_improve, 6);
        // The training seed's share of this Δ's variance: empty with one run a side.
        row.AddFixedOrEmpty(b.c.train_share, 6);
        vs_base = FormatRelative(b.c.delta) + (b.c.delta.significant() ? "*" : "");
        if (!std::isnan(b.c.train_share))
          vs_base += " (seed " + TrainShareText(b.c.train_share) + ")";
      } else {
        row.Add("").Add("").Add("").Add("").Add("");
        if (has_base && i == base)
          vs_base = "(base)";
        else if (base_cell)
          ++result.uncompared;
      }
      csv += row.Finish();
      ++result.rows;
      // Runs and the training seed's share of Δ's variance: what more runs would narrow.
      const size_t runs = columns[kSummaryColumns.size()];
      const size_t share = columns[kSummaryColumns.size() + kRunColumns.size() - 1];
      result.table +=
          TableLine(CellName(i), PointText(o.spec.points[i]), method, uavs,
                    reader.field(columns[3]), reader.field(columns[5]),
                    runs == kNoColumn || reader.field(runs).empty() ? "1" : reader.field(runs),
                    share == kNoColumn ? "-" : ShareText(reader.field(share)), vs_base);
    }
  }
  if (!result.table.empty())
    result.table =
        TableLine("cell", "point", "method", "uavs", "profit", "delta", "runs", "train share",
                  has_base ? "vs " + CellName(base) + " (the base cell)" : "vs base") +
        result.table;
  WriteFileAtomically(result.csv_path, csv);
  return result;
}

}  // namespace tsrl
