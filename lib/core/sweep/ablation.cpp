#include "core/sweep/ablation.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <tuple>

#include "core/config/run_folder.h"
#include "core/eval/over_runs.h"
#include "core/eval/paired.h"
#include "core/eval/run_results.h"
#include "core/eval/tables.h"
#include "core/policy/learned_methods.h"
#include "core/policy/model_card.h"
#include "core/policy/registry.h"
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/folder_lock.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

// One row of the ablation: a method (its label in the tables and in its cell's results.csv),
// the sweep cell that evaluates it, and what that cell trains ("" when the cell's TSRL model
// is flown another way: w/o VS, an eval-time ablation).
struct Variant {
  std::string label;
  size_t cell;
  std::string trains;
};

// TSRL and its ablations, named by their descriptors (core/policy/learned_methods.h) and the
// registry's eval-time w/o VS.
const std::vector<Variant>& Variants() {
  static const std::vector<Variant> variants = {
      {FindLearnedMethod("tsrl").label, 0, FindLearnedMethod("tsrl").name},
      {FindLearnedMethod("wo-sd").label, 1, FindLearnedMethod("wo-sd").name},
      {FindLearnedMethod("wo-sr").label, 2, FindLearnedMethod("wo-sr").name},
      {FindMethod("wo-vs").name, 0, ""},
  };
  return variants;
}
const Variant& Reference() { return Variants()[0]; }
bool IsReference(const Variant& v) { return &v == &Reference(); }

std::vector<std::string> SeedList(const std::string& text) {
  std::vector<std::string> seeds;
  for (const auto& seed : Split(text, ','))
    if (!Trim(seed).empty()) seeds.push_back(std::string(Trim(seed)));
  return seeds;
}

// The model, or with training seeds each of its seed-<s> runs, must be a finished TSRL.
void CheckTsrlModel(const std::string& model, const std::string& train_seeds) {
  std::vector<std::string> runs = {model};
  if (!train_seeds.empty()) {
    runs.clear();
    for (const auto& seed : SeedList(train_seeds)) runs.push_back(JoinPath(model, "seed-" + seed));
  }
  for (const auto& run : runs) {
    if (!train_seeds.empty() && !FileExists(JoinPath(run, "model.yaml")))
      throw UsageError("--model " + model + " with --train-seeds " + train_seeds + ": " + run +
                       " has no model.yaml (train every seed into <model>/seed-<s>)");
    const ModelCard card = ReadCheckedModelCard(run);
    if (card.method != Reference().label)
      throw UsageError("--model " + run + ": " + card.path + " is a " + card.method +
                       " model, not " + Reference().label +
                       " (train it with tsrl train-high --method " + Reference().trains + ")");
    RequireCompleteRun(run, "--model", false);
  }
}

// Cell 0's train-high is the given model: a link, so its training is seen as complete.
void LinkModel(const AblationSetup& setup) {
  const std::string cell = JoinPath(setup.out_dir, CellName(0));
  const std::string link = JoinPath(cell, "train-high");
  EnsureDirectory(cell);
  std::error_code ec;
  if (std::filesystem::read_symlink(link, ec).string() == setup.model && !ec) return;
  if (FileExists(link))
    throw UsageError(link + " already exists and is not a link to --model " + setup.model +
                     "; choose another --out");
  std::filesystem::create_directory_symlink(setup.model, link, ec);
  if (ec) throw RuntimeError("cannot link " + link + " to " + setup.model + ": " + ec.message());
}

// A YAML document's content, comments and layout aside.
bool SameYaml(const YAML::Node& a, const YAML::Node& b) {
  if (a.Type() != b.Type()) return false;
  if (a.IsScalar()) return a.Scalar() == b.Scalar();
  if (a.size() != b.size()) return false;
  if (a.IsSequence()) {
    for (size_t i = 0; i < a.size(); ++i)
      if (!SameYaml(a[i], b[i])) return false;
    return true;
  }
  for (auto x = a.begin(), y = b.begin(); x != a.end(); ++x, ++y)
    if (x->first.Scalar() != y->first.Scalar() || !SameYaml(x->second, y->second)) return false;
  return true;
}

std::string AblationSpecYaml(const AblationSetup& s) {
  YAML::Emitter out;
  out << YAML::Comment(
      "The ablation study (docs/running.md §11), written by tsrl ablate: cell 0 trains TSRL and\n"
      "evaluates it with w/o VS, cell 1 trains w/o SD, cell 2 w/o SR.");
  out << YAML::BeginMap;
  out << YAML::Key << "data" << YAML::Value << YAML::DoubleQuoted << s.data;
  out << YAML::Key << "low" << YAML::Value << YAML::DoubleQuoted << s.low;
  out << YAML::Key << "seeds" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& seed : SeedList(s.seeds)) out << seed;
  out << YAML::EndSeq;
  if (!s.train_seeds.empty()) {
    out << YAML::Key << "train_seeds" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& seed : SeedList(s.train_seeds)) out << seed;
    out << YAML::EndSeq;
  }
  for (const auto& [key, items] : {std::pair{"config", &s.configs}, std::pair{"set", &s.sets}}) {
    if (items->empty()) continue;
    out << YAML::Key << key << YAML::Value << YAML::BeginSeq;
    for (const auto& item : *items) out << YAML::DoubleQuoted << item;
    out << YAML::EndSeq;
  }
  out << YAML::Key << "stages" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "train-high" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::EndMap;
  out << YAML::Key << "eval" << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "uavs" << YAML::Value << YAML::DoubleQuoted << s.uavs;
  out << YAML::Key << "split" << YAML::Value << s.split << YAML::EndMap;
  out << YAML::EndMap;
  out << YAML::Key << "points" << YAML::Value << YAML::BeginSeq;
  for (const Variant& trained : Variants()) {
    if (trained.trains.empty()) continue;
    // The cell's eval also flies the variants that reuse its model (w/o VS in cell 0).
    std::vector<std::string> also;
    for (const Variant& v : Variants())
      if (v.trains.empty() && v.cell == trained.cell)
        also.push_back(FindMethod(v.label).aliases[0]);
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "train-high.method" << YAML::Value << trained.trains;
    out << YAML::Key << "eval.baseline" << YAML::Value << Join(also, ",");  // "" for none
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

// (cell, method, uavs) -> its runs
using CellResults = std::map<std::tuple<size_t, std::string, int>, RunResults>;

// A cell's results.csv into `out`. Variants trained from scratch (--set
// high.train.init=random) are the study's variants all the same: eval's "(scratch)" label is
// dropped here and said once in the table.
void ReadResults(const std::string& path, size_t cell, CellResults* out, std::string* city,
                 bool* scratch) {
  ResultsFile file = ReadRunResults(path);
  if (!file.methods.empty()) *city = file.city;
  for (auto& [key, runs] : file.methods) {
    std::string method = key.first;
    if (method.size() > kScratchSuffix.size() &&
        method.compare(method.size() - kScratchSuffix.size(), kScratchSuffix.size(),
                       kScratchSuffix) == 0) {
      method.resize(method.size() - kScratchSuffix.size());
      *scratch = true;
    }
    RunResults& merged = (*out)[{cell, method, key.second}];
    for (auto& [seed, profits] : runs) merged[seed].merge(profits);
  }
}

double PopulationStd(const std::vector<double>& v) {
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.empty() ? 0 : std::sqrt(s / double(v.size()));
}

// The episodes of the reference's first run: every other run, the reference's own included,
// must have played them all (OnEpisodes says which one lacks which).
std::vector<Episode> ReferenceEpisodes(const RunResults& reference) {
  std::vector<Episode> episodes;
  for (const auto& entry : reference.begin()->second) episodes.push_back(entry.first);
  return episodes;
}

std::string RuntimeCsv(const SweepOptions& sweep, const std::string& city) {
  std::string csv = CsvHeader({"city", "method", "uavs", "decision_ms"});
  for (size_t cell : {size_t(0), size_t(1)}) {
    const std::string path =
        JoinPath(JoinPath(JoinPath(sweep.out_dir, CellName(cell)), "eval"), "summary.csv");
    CsvReader reader(path);
    const auto c = RequireColumns(reader, {"method", "uavs", "decision_ms"});
    const std::string wanted = Variants()[cell].label;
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
  if (!s.model.empty()) CheckTsrlModel(s.model, s.train_seeds);
  const std::string spec = AblationSpecYaml(s);
  const std::string path = JoinPath(s.out_dir, "ablation.yaml");
  // `ablate --cell` processes started at once on a new folder take turns (as the sweep's do).
  const FolderLock turn = FolderLock::AwaitDirectory(s.out_dir);
  if (FileExists(path)) {
    // Compared as YAML, not as text, so that the same study written with other quoting
    // continues; the file is kept as it is, the sweep's spec.yaml copy too.
    bool same = false;
    try {
      same = SameYaml(YAML::Load(ReadFile(path)), YAML::Load(spec));
    } catch (const YAML::Exception&) {
    }
    if (!same)
      throw UsageError(s.out_dir + " holds an ablation with other inputs (see " + path +
                       "); choose another --out");
  } else {
    RequireOwnFolder(s.out_dir, "ablate");  // a new or empty folder, not a user's or a city's
    EnsureDirectory(s.out_dir);
    WriteFileAtomically(path, spec);
  }
  if (!s.model.empty()) LinkModel(s);
  return path;
}

AblationTables WriteAblationTables(const SweepOptions& sweep) {
  CellResults results;
  std::string city;
  bool scratch = false;
  const std::string reference_results =
      JoinPath(JoinPath(JoinPath(sweep.out_dir, CellName(0)), "eval"), "results.csv");
  for (size_t cell = 0; cell < 3; ++cell)
    ReadResults(JoinPath(JoinPath(JoinPath(sweep.out_dir, CellName(cell)), "eval"), "results.csv"),
                cell, &results, &city, &scratch);
  std::vector<int> fleets;
  for (const auto& [key, runs] : results)
    if (std::get<0>(key) == Reference().cell && std::get<1>(key) == Reference().label)
      fleets.push_back(std::get<2>(key));
  if (fleets.empty())
    throw RuntimeError(reference_results + " has no " + Reference().label + " rows");
  const StatsConfig stats = CellConfig(sweep.spec, sweep.spec.points[0]).stats;
  const BootstrapOptions bootstrap{stats.bootstrap_reps, stats.bootstrap_seed};

  AblationTables out;
  std::string csv =
      CsvHeader({"city", "variant", "uavs", "profit_mean", "profit_std", "delta_vs_tsrl",
                 "delta_ci_low", "delta_ci_high", "runs", "train_std", "p_improve", "p_improve_low",
                 "p_improve_high", "delta_interval", "train_share"});
  bool several = false;
  // Per variant, the training seed's share of each Δ's variance by fleet size (stdout only).
  std::vector<std::string> shares;
  for (const Variant& v : Variants()) {
    std::string row_text = fmt::format("{:<8}", v.label);
    std::vector<std::string> variant_shares;
    for (int uavs : fleets) {
      const RunResults& ref = results[{Reference().cell, Reference().label, uavs}];
      const auto found = results.find({v.cell, v.label, uavs});
      if (found == results.end())
        throw RuntimeError(CellName(v.cell) + " has no " + v.label + " rows for " +
                           std::to_string(uavs) + " UAVs in its results.csv");
      const std::vector<Episode> episodes = ReferenceEpisodes(ref);
      const RunProfits a = OnEpisodes(ref, episodes, Reference().label, Reference().label);
      const RunProfits b = OnEpisodes(found->second, episodes, v.label, Reference().label);
      // w/o VS flies TSRL's own runs: run by run, the same models.
      const RunsComparison c = CompareRuns(
          a, b, bootstrap,
          v.cell == Reference().cell ? RunPairing::kSameRuns : RunPairing::kIndependent);
      several |= b.size() > 1;
      std::vector<double> pooled;
      for (const auto& run : b) pooled.insert(pooled.end(), run.begin(), run.end());
      CsvLine row;
      row.Add(city)
          .Add(v.label)
          .Add(uavs)
          .AddFixed(c.delta.mean_b, 4)
          .AddFixed(PopulationStd(pooled), 4);
      if (IsReference(v))
        row.Add("").Add("").Add("");
      else
        row.AddFixed(c.delta.relative(), 6)
            .AddFixed(c.delta.relative_low(), 6)
            .AddFixed(c.delta.relative_high(), 6);
      row.Add(static_cast<int64_t>(b.size()));
      const double train_std = BetweenRunStd(b);
      row.AddFixedOrEmpty(train_std, 4);
      if (IsReference(v)) {
        row.Add("").Add("").Add("").Add("").Add("");
      } else {
        row.AddFixed(c.p_improve, 6).AddFixed(c.p_improve_low, 6).AddFixed(c.p_improve_high, 6);
        row.Add(c.bootstrapped ? "two-level-bootstrap" : "paired-t");
        row.AddFixedOrEmpty(c.train_share, 6);
        variant_shares.push_back(TrainShareText(c.train_share));
      }
      csv += row.Finish();
      row_text += fmt::format(" | {:5.2f} {:<24}", c.delta.mean_b / 1e4,
                              IsReference(v)
                                  ? "(reference)"
                                  : FormatRelative(c.delta) + (c.delta.significant() ? "*" : ""));
    }
    out.table += row_text + "\n";
    if (!variant_shares.empty()) shares.push_back(v.label + " " + Join(variant_shares, " / "));
  }
  if (several)
    out.table +=
        "training seed's share of each Δ's variance, by fleet size: " + Join(shares, ", ") + "\n";
  std::string header = city + (scratch ? " (every variant trained from scratch)" : "") +
                       ": profit (x10^4 cents/day) and Δ vs " + Reference().label +
                       (several ? ", two-level paired bootstrap over the training runs and the "
                                  "episodes, 95 % interval\n"
                                : ", paired, 95 % interval (one training run each: the "
                                  "intervals do not cover the training seed)\n");
  header += "variant ";
  for (int uavs : fleets) header += fmt::format(" | uavs={:<26}", uavs);
  out.table = header + "\n" + out.table;
  out.ablation_csv = JoinPath(sweep.out_dir, "ablation.csv");
  out.runtime_csv = JoinPath(sweep.out_dir, "runtime.csv");
  WriteFileAtomically(out.ablation_csv, csv);
  WriteFileAtomically(out.runtime_csv, RuntimeCsv(sweep, city));
  return out;
}

}  // namespace tsrl
