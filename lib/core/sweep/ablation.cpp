#include "core/sweep/ablation.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <tuple>

#include "core/config/run_folder.h"
#include "core/eval/paired.h"
#include "core/policy/model_card.h"
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

struct Variant {
  const char* label;   // as the tables print it
  size_t cell;         // the sweep cell that evaluates it
  const char* method;  // its method label in that cell's results.csv
};
constexpr Variant kVariants[] = {
    {"TSRL", 0, "TSRL"}, {"w/o SD", 1, "w/o SD"}, {"w/o SR", 2, "w/o SR"}, {"w/o VS", 0, "w/o VS"}};

std::string Quoted(const std::string& text) { return "\"" + text + "\""; }

void CheckTsrlModel(const std::string& model) {
  const ModelCard card = ReadModelCard(model);
  if (card.method != "TSRL")
    throw UsageError("--model " + model + ": " + card.path + " is a " + card.method +
                     " model, not TSRL (train it with tsrl train-high --method tsrl)");
  RequireCompleteRun(model, "--model", false);
}

// Cell 0's train-high is the given model: a link, so its training is seen as complete.
void LinkModel(const AblationSetup& setup) {
  const std::string cell = JoinPath(setup.out_dir, CellName(0));
  const std::string link = JoinPath(cell, "train-high");
  EnsureDirectory(cell);
  char target[4096];
  const ssize_t n = ::readlink(link.c_str(), target, sizeof target - 1);
  if (n > 0 && std::string(target, n) == setup.model) return;
  if (FileExists(link))
    throw UsageError(link + " already exists and is not a link to --model " + setup.model +
                     "; choose another --out");
  if (::symlink(setup.model.c_str(), link.c_str()) != 0)
    throw RuntimeError("cannot link " + link + " to " + setup.model);
}

using EpisodeProfits = std::map<std::pair<std::string, std::string>, double>;  // (date, seed)
// (cell, method, uavs) -> the episodes' profits
using CellResults = std::map<std::tuple<size_t, std::string, int>, EpisodeProfits>;

void ReadResults(const std::string& path, size_t cell, CellResults* out, std::string* city) {
  CsvReader csv(path);
  const auto c = RequireColumns(csv, {"city", "method", "uavs", "date", "seed", "profit"});
  while (csv.Next()) {
    *city = std::string(csv.field(c[0]));
    const int uavs = int(ParseInt(csv.field(c[2])).value_or(0));
    (*out)[{cell, std::string(csv.field(c[1])), uavs}]
          [{std::string(csv.field(c[3])), std::string(csv.field(c[4]))}] =
              ParseDouble(csv.field(c[5])).value_or(NAN);
  }
}

double PopulationStd(const std::vector<double>& v) {
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.empty() ? 0 : std::sqrt(s / double(v.size()));
}

std::string RuntimeCsv(const SweepOptions& sweep, const std::string& city) {
  std::string csv = CsvHeader({"city", "method", "uavs", "decision_ms"});
  for (size_t cell : {size_t(0), size_t(1)}) {
    const std::string path =
        JoinPath(JoinPath(JoinPath(sweep.out_dir, CellName(cell)), "eval"), "summary.csv");
    CsvReader reader(path);
    const auto c = RequireColumns(reader, {"method", "uavs", "decision_ms"});
    const std::string wanted = kVariants[cell].method;
    while (reader.Next())
      if (reader.field(c[0]) == wanted)
        csv += CsvLine()
                   .Add(city)
                   .Add(wanted)
                   .Add(reader.field(c[1]))
                   .Add(reader.field(c[2]))
                   .Finish();
  }
  return csv;
}

}  // namespace

std::string WriteAblationSpec(const AblationSetup& s) {
  if (!s.model.empty()) CheckTsrlModel(s.model);
  std::string spec =
      "# The ablation study (docs/running.md §11), written by tsrl ablate: cell 0 trains TSRL and\n"
      "# evaluates it with w/o VS, cell 1 trains w/o SD, cell 2 w/o SR.\n";
  spec += "data: " + Quoted(s.data) + "\nlow: " + Quoted(s.low) + "\n";
  spec += "seeds: [" + s.seeds + "]\n";
  if (!s.configs.empty()) {
    spec += "config:\n";
    for (const auto& c : s.configs) spec += "  - " + Quoted(c) + "\n";
  }
  if (!s.sets.empty()) {
    spec += "set:\n";
    for (const auto& v : s.sets) spec += "  - " + Quoted(v) + "\n";
  }
  spec +=
      "stages:\n  train-high: {}\n  eval: {uavs: " + Quoted(s.uavs) + ", split: " + s.split + "}\n";
  spec +=
      "points:\n"
      "  - {train-high.method: tsrl, eval.baseline: wo-vs}\n"
      "  - {train-high.method: wo-sd, eval.baseline: \"\"}\n"
      "  - {train-high.method: wo-sr, eval.baseline: \"\"}\n";
  EnsureDirectory(s.out_dir);
  const std::string path = JoinPath(s.out_dir, "ablation.yaml");
  if (FileExists(path) && ReadFile(path) != spec)
    throw UsageError(s.out_dir + " holds an ablation with other inputs (see " + path +
                     "); choose another --out");
  WriteFileAtomically(path, spec);
  if (!s.model.empty()) LinkModel(s);
  return path;
}

AblationTables WriteAblationTables(const SweepOptions& sweep) {
  CellResults results;
  std::string city;
  for (size_t cell = 0; cell < 3; ++cell)
    ReadResults(JoinPath(JoinPath(JoinPath(sweep.out_dir, CellName(cell)), "eval"), "results.csv"),
                cell, &results, &city);
  std::vector<int> fleets;
  for (const auto& [key, profits] : results)
    if (std::get<0>(key) == 0 && std::get<1>(key) == "TSRL") fleets.push_back(std::get<2>(key));

  AblationTables out;
  std::string csv = CsvHeader({"city", "variant", "uavs", "profit_mean", "profit_std",
                               "delta_vs_tsrl", "delta_ci_low", "delta_ci_high"});
  char line[160];
  for (const Variant& v : kVariants) {
    std::string row_text = std::string(v.label) + std::string(8 - std::string(v.label).size(), ' ');
    for (int uavs : fleets) {
      const EpisodeProfits& ref = results[{0, "TSRL", uavs}];
      const auto found = results.find({v.cell, v.method, uavs});
      if (found == results.end())
        throw RuntimeError(CellName(v.cell) + " has no " + v.method + " rows for " +
                           std::to_string(uavs) + " UAVs in its results.csv");
      std::vector<double> a, b;
      for (const auto& [episode, profit] : ref) {
        const auto match = found->second.find(episode);
        if (match == found->second.end())
          throw RuntimeError(std::string(v.label) + " lacks the episode " + episode.first +
                             " seed " + episode.second + " that TSRL played");
        a.push_back(profit);
        b.push_back(match->second);
      }
      const PairedDelta d = ComparePaired(a, b);
      CsvLine row;
      row.Add(city).Add(v.label).Add(uavs).AddFixed(Mean(b), 4).AddFixed(PopulationStd(b), 4);
      if (v.cell == 0 && std::string(v.method) == "TSRL")
        row.Add("").Add("").Add("");
      else
        row.AddFixed(d.relative(), 6).AddFixed(d.relative_low(), 6).AddFixed(d.relative_high(), 6);
      csv += row.Finish();
      std::snprintf(line, sizeof line, " | %5.2f %-24s", Mean(b) / 1e4,
                    std::string(v.cell == 0 && std::string(v.method) == "TSRL"
                                    ? "(reference)"
                                    : FormatRelative(d) + (d.significant() ? "*" : ""))
                        .c_str());
      row_text += line;
    }
    out.table += row_text + "\n";
  }
  std::string header = city + ": profit (x10^4 cents/day) and Δ vs TSRL, paired, 95 % interval\n";
  header += "variant ";
  for (int uavs : fleets) {
    std::snprintf(line, sizeof line, " | uavs=%-26d", uavs);
    header += line;
  }
  out.table = header + "\n" + out.table;
  out.ablation_csv = JoinPath(sweep.out_dir, "ablation.csv");
  out.runtime_csv = JoinPath(sweep.out_dir, "runtime.csv");
  WriteFileAtomically(out.ablation_csv, csv);
  WriteFileAtomically(out.runtime_csv, RuntimeCsv(sweep, city));
  return out;
}

}  // namespace tsrl
