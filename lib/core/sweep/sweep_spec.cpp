#include "core/sweep/sweep_spec.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "core/sweep/stage_flags.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

constexpr StageKind kStageOrder[] = {StageKind::kCity, StageKind::kTuneSpeed, StageKind::kTrainLow,
                                     StageKind::kTrainHigh, StageKind::kEval};

// Flags the sweep itself sets on every stage; a spec may not give them.
const std::set<std::string> kWiredFlags = {"out",       "data",  "low",      "model",   "tuned",
                                           "seeds",     "set",   "config",   "threads", "resume",
                                           "log-level", "trace", "synthetic"};

// `train-high.variant` -> the stage and flag; false for a config key.
bool SplitStageFlag(const std::string& key, StageKind* kind, std::string* flag) {
  const size_t dot = key.find('.');
  if (dot == std::string::npos) return false;
  const std::string stage = key.substr(0, dot);
  for (StageKind k : kStageOrder)
    if (stage == StageName(k)) {
      *kind = k;
      *flag = key.substr(dot + 1);
      return true;
    }
  return false;
}

class SpecReader {
 public:
  explicit SpecReader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& message) const {
    std::string where = path_;
    if (node.IsDefined() && node.Mark().line >= 0)
      where += ":" + std::to_string(node.Mark().line + 1);
    throw UsageError(where + ": " + message);
  }

  // A value as a --set would write it: scalars as they are, sequences in flow style.
  std::string ValueText(const YAML::Node& node, const std::string& key) const {
    if (node.IsScalar()) return node.Scalar();
    if (node.IsSequence()) {
      YAML::Emitter out;
      out << YAML::Flow << node;
      return out.c_str();
    }
    Fail(node, "'" + key + "' needs a value, not a mapping");
  }

  // A stage flag's value: a list is joined with commas, as the subcommands take it.
  std::string FlagText(const YAML::Node& node, const std::string& key) const {
    return node.IsSequence() ? Join(StringList(node, key), ",") : ValueText(node, key);
  }

  // yaml-cpp keeps both entries of a key given twice; the second would silently win or add a
  // column, so it is refused.
  void RequireUniqueKeys(const YAML::Node& map, const std::string& what) const {
    std::map<std::string, int> first_line;
    for (const auto& entry : map) {
      const auto [seen, fresh] = first_line.emplace(entry.first.Scalar(), entry.first.Mark().line);
      if (!fresh)
        Fail(entry.first, what + " '" + entry.first.Scalar() + "' is given twice (first on line " +
                              std::to_string(seen->second + 1) + ")");
    }
  }

  // Runs `check`, which throws UsageError without a location, and adds the file and line.
  template <class Check>
  void At(const YAML::Node& node, Check&& check) const {
    try {
      check();
    } catch (const UsageError& e) {
      Fail(node, e.what());
    }
  }

  std::vector<std::string> StringList(const YAML::Node& node, const std::string& key) const {
    if (node.IsScalar()) return {node.Scalar()};
    if (!node.IsSequence()) Fail(node, "'" + key + "' must be a list");
    std::vector<std::string> out;
    for (const auto& item : node) {
      if (!item.IsScalar()) Fail(item, "'" + key + "' must be a list of values");
      out.push_back(item.Scalar());
    }
    return out;
  }

  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

StageKind ParseStageKind(const SpecReader& reader, const YAML::Node& node,
                         const std::string& name) {
  for (StageKind kind : kStageOrder)
    if (name == StageName(kind)) return kind;
  reader.Fail(
      node, "unknown stage '" + name + "' (stages: city, tune-speed, train-low, train-high, eval)");
}

Stage ParseStage(const SpecReader& reader, const YAML::Node& name_node, const YAML::Node& body,
                 std::string* city_preset) {
  const std::string name = name_node.Scalar();
  Stage stage{ParseStageKind(reader, name_node, name), {}};
  if (body.IsNull()) return stage;
  if (!body.IsMap()) reader.Fail(body, "stage '" + name + "' takes a mapping of its flags");
  reader.RequireUniqueKeys(body, "stage '" + name + "': flag");
  for (const auto& entry : body) {
    const std::string flag = entry.first.Scalar();
    if (kWiredFlags.count(flag))
      reader.Fail(entry.first, "stage '" + name + "': --" + flag +
                                   " is set by the sweep itself (docs/running.md §10)");
    if (stage.kind == StageKind::kCity) {
      if (flag != "preset")
        reader.Fail(entry.first, "stage 'city' takes only 'preset' (e.g. hangzhou)");
      *city_preset = reader.ValueText(entry.second, flag);
      continue;
    }
    const std::string value = reader.FlagText(entry.second, flag);
    reader.At(entry.first, [&] { CheckStageFlag(stage.kind, flag, value); });
    stage.flags.emplace_back(flag, value);
  }
  return stage;
}

void ParseStages(const SpecReader& reader, const YAML::Node& node, SweepSpec* spec) {
  if (!node.IsMap() || node.size() == 0)
    reader.Fail(node, "'stages' must map stage names to their flags, e.g. {train-high: {}}");
  reader.RequireUniqueKeys(node, "stage");
  std::vector<Stage> stages;
  for (const auto& entry : node)
    stages.push_back(ParseStage(reader, entry.first, entry.second, &spec->city_preset));
  for (StageKind kind : kStageOrder)
    for (const Stage& stage : stages)
      if (stage.kind == kind) spec->stages.push_back(stage);
}

// A `<stage>.<flag>` key of the grid or the points: its stage runs and may take the flag.
void CheckStageFlagKey(const SpecReader& reader, const YAML::Node& where, const SweepSpec& spec,
                       const std::string& key) {
  StageKind kind;
  std::string flag;
  if (!SplitStageFlag(key, &kind, &flag)) return;
  if (!spec.Has(kind))
    reader.Fail(where, "'" + key + "' varies a flag of stage '" + StageName(kind) +
                           "', which the spec does not run");
  if (kWiredFlags.count(flag) || kind == StageKind::kCity)
    reader.Fail(where, "'" + key + "': that flag is set by the sweep itself");
  reader.At(where, [&] { CheckStageFlagName(kind, flag); });
}

// A value of a grid or point key: a stage flag's is checked as its stage checks it (an empty
// one leaves the flag out), a config key's when the points are resolved.
std::string PointValue(const SpecReader& reader, const YAML::Node& node, const std::string& key) {
  StageKind kind;
  std::string flag;
  if (!SplitStageFlag(key, &kind, &flag)) return reader.ValueText(node, key);
  const std::string value = reader.FlagText(node, key);
  if (!value.empty()) reader.At(node, [&] { CheckStageFlag(kind, flag, value); });
  return value;
}

void CheckPoint(const SpecReader& reader, const YAML::Node& where, const SweepSpec& spec,
                const SweepPoint& point) {
  reader.At(where, [&] { (void)CellConfig(spec, point); });
}

// The cells a spec makes, counted before they are made: "9 cells (3 x 3)", "9 points".
struct CellCount {
  size_t cells = 1;
  bool overflow = false;  // more than 2^64
  std::string unit = "cells";
  std::string factors;  // "3 x 3", or ""
};

// Refuses more cells than --max-cells allows, a cell counted once per training seed: the limit
// guards the runs a sweep starts and the Slurm arrays it submits, and with train_seeds each
// training run is an array task of its own (sweep-train.sbatch).
void CheckSweepSize(const SpecReader& reader, const YAML::Node& where, const SweepSpec& spec,
                    const CellCount& count) {
  const size_t max = spec.overrides.max_cells, seeds = spec.train_seeds.size();
  size_t runs = count.cells;
  const bool overflow =
      count.overflow || (seeds > 0 && __builtin_mul_overflow(count.cells, seeds, &runs));
  if (!overflow && runs <= max) return;
  auto number = [](bool over, size_t n) { return over ? "more than 2^64" : std::to_string(n); };
  std::string cells = number(count.overflow, count.cells) + " " + count.unit;
  if (!count.factors.empty()) cells += " (" + count.factors + ")";
  const std::string limit = ", more than --max-cells " + std::to_string(max) + " allows (";
  const std::string what =
      seeds == 0 ? cells + limit + "each cell is a whole run of its stages)"
                 : number(overflow, runs) + " training runs (" + cells + " x " +
                       std::to_string(seeds) + " train_seeds)" + limit +
                       "each is a whole train-high run, and an array task of its own on Slurm)";
  reader.Fail(where, "the spec has " + what + "; give a larger --max-cells if that many are meant");
}

void ParseGrid(const SpecReader& reader, const YAML::Node& grid, SweepSpec* spec) {
  if (!grid.IsMap()) reader.Fail(grid, "'grid' must map config keys to value lists");
  reader.RequireUniqueKeys(grid, "grid key");
  std::vector<std::vector<std::string>> values;
  std::vector<std::string> sizes;
  CellCount count;
  for (const auto& entry : grid) {
    const std::string key = entry.first.Scalar();
    spec->keys.push_back(key);
    if (!entry.second.IsSequence() || entry.second.size() == 0)
      reader.Fail(entry.second, "grid key '" + key + "' needs a non-empty list");
    CheckStageFlagKey(reader, entry.first, *spec, key);
    std::vector<std::string> texts;
    for (const auto& v : entry.second) texts.push_back(PointValue(reader, v, key));
    values.push_back(texts);
    sizes.push_back(std::to_string(texts.size()));
    count.overflow |= __builtin_mul_overflow(count.cells, texts.size(), &count.cells);
  }
  // Counted before the product is made: a huge grid is refused at once, not after minutes.
  if (sizes.size() > 1) count.factors = Join(sizes, " x ");
  CheckSweepSize(reader, grid, *spec, count);
  std::vector<size_t> index(values.size(), 0);
  while (true) {  // the full product, last key fastest
    if (spec->points.size() % 1024 == 0) CheckInterrupt();
    SweepPoint point;
    for (size_t k = 0; k < values.size(); ++k)
      point.emplace_back(spec->keys[k], values[k][index[k]]);
    spec->points.push_back(point);
    size_t k = values.size();
    while (k > 0 && ++index[k - 1] == values[k - 1].size()) index[--k] = 0;
    if (k == 0) break;
  }
}

void ParsePoints(const SpecReader& reader, const YAML::Node& list, SweepSpec* spec) {
  if (!list.IsSequence()) reader.Fail(list, "'points' must be a list of {key: value} mappings");
  CheckSweepSize(reader, list, *spec, {list.size(), false, "points", ""});
  for (const auto& item : list) {
    if (!item.IsMap()) reader.Fail(item, "every point is a mapping of config keys to values");
    reader.RequireUniqueKeys(item, "point key");
    for (const auto& entry : item) {
      const std::string key = entry.first.Scalar();
      if (std::find(spec->keys.begin(), spec->keys.end(), key) != spec->keys.end()) continue;
      CheckStageFlagKey(reader, entry.first, *spec, key);
      spec->keys.push_back(key);
    }
  }
  for (const auto& item : list) {
    CheckInterrupt();
    SweepPoint point;
    for (const auto& key : spec->keys) {
      if (!item[key])
        reader.Fail(item, "point lacks '" + key + "' (every point names the same keys)");
      point.emplace_back(key, PointValue(reader, item[key], key));
    }
    spec->points.push_back(point);
  }
}

// `seeds: 3` or `train_seeds: 3` reads as three but would be one, the seed 3.
void RequireSeedList(const SpecReader& reader, const YAML::Node& list, const std::string& field,
                     const std::string& what) {
  if (list.IsScalar())
    reader.Fail(list, "'" + field + ": " + list.Scalar() +
                          "' is one value, not a list of seeds: write the seeds as a list, e.g. "
                          "'" +
                          field + ": [0, 1, 2]' for three " + what);
}

// `train_seeds: [0, 1, 2]`: distinct seeds, and a train-high stage to train with them.
void ParseTrainSeeds(const SpecReader& reader, const YAML::Node& list, SweepSpec* spec) {
  if (!spec->Has(StageKind::kTrainHigh))
    reader.Fail(list, "'train_seeds' needs a train-high stage (the seeds are its runs)");
  RequireSeedList(reader, list, "train_seeds", "training runs");
  std::set<uint64_t> seen;
  for (const auto& s : reader.StringList(list, "train_seeds")) {
    int64_t seed = 0;
    reader.At(list, [&] { seed = ParseIntegerAs("high.train.seed", s, "train_seeds"); });
    if (!seen.insert(seed).second) reader.Fail(list, "'train_seeds' lists " + s + " twice");
    spec->train_seeds.push_back(seed);
  }
  if (spec->train_seeds.empty()) reader.Fail(list, "'train_seeds' needs at least one seed");
}

void CheckLowKeys(const SpecReader& reader, const YAML::Node& root, const SweepSpec& spec) {
  if (spec.low.empty()) return;
  for (const auto& key : spec.keys)
    if (key.rfind("low.", 0) == 0)
      reader.Fail(root, "grid key '" + key +
                            "' changes Stage I, but --low / 'low' gives a "
                            "trained controller; drop one of them");
}

}  // namespace

const char* StageName(StageKind kind) {
  switch (kind) {
    case StageKind::kCity:
      return "city";
    case StageKind::kTuneSpeed:
      return "tune-speed";
    case StageKind::kTrainLow:
      return "train-low";
    case StageKind::kTrainHigh:
      return "train-high";
    case StageKind::kEval:
      return "eval";
  }
  return "?";
}

bool SweepSpec::Has(StageKind kind) const { return Find(kind) != nullptr; }

const Stage* SweepSpec::Find(StageKind kind) const {
  for (const Stage& s : stages)
    if (s.kind == kind) return &s;
  return nullptr;
}

SweepSpec LoadSweepSpec(const std::string& path, const SweepOverrides& overrides) {
  RejectDirectory(path);
  SweepSpec spec;
  spec.path = AbsolutePath(path);  // the script and the advice run from anywhere
  spec.text = ReadSmallFile(path, kMaxConfigFileBytes, "sweep spec");
  SpecReader reader(path);
  YAML::Node root;
  try {
    root = YAML::Load(spec.text);
  } catch (const YAML::Exception& e) {
    throw UsageError(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!root.IsMap()) reader.Fail(root, "a sweep spec is a mapping (docs/running.md §10)");
  reader.RequireUniqueKeys(root, "field");
  static const std::set<std::string> kFields = {"data",   "low",  "config", "set",        "seeds",
                                                "stages", "grid", "points", "train_seeds"};
  for (const auto& entry : root)
    if (!kFields.count(entry.first.Scalar()))
      reader.Fail(entry.first, "unknown field '" + entry.first.Scalar() +
                                   "' (fields: data, low, config, set, seeds, train_seeds, "
                                   "stages, grid, points)");
  if (!root["stages"]) reader.Fail(root, "missing 'stages'");
  ParseStages(reader, root["stages"], &spec);
  spec.data = AbsolutePath(!overrides.data.empty() ? overrides.data
                           : root["data"]          ? root["data"].Scalar()
                                                   : "");
  spec.low = AbsolutePath(!overrides.low.empty() ? overrides.low
                          : root["low"]          ? root["low"].Scalar()
                                                 : "");
  // Inputs are checked now, not by every cell after it started.
  if (!spec.data.empty() && !FileExists(JoinPath(spec.data, "meta.yaml")))
    reader.Fail(root, "city folder " + spec.data +
                          " has no meta.yaml (make it with tsrl preprocess and fetch-weather)");
  if (!spec.low.empty() && !FileExists(JoinPath(spec.low, "low.yaml")))
    reader.Fail(root, "velocity controller " + spec.low + " has no low.yaml (a train-low folder)");
  if (spec.data.empty() && !spec.Has(StageKind::kCity))
    reader.Fail(root, "no city folder: give 'data', --data, or a 'city' stage");
  if (!spec.data.empty() && spec.Has(StageKind::kCity))
    spec.stages.erase(spec.stages.begin());  // a given city folder replaces the city stage
  if (!spec.low.empty() && spec.Has(StageKind::kTrainLow))
    spec.stages.erase(spec.stages.begin() + (spec.Find(StageKind::kTrainLow) - &spec.stages[0]));
  if (spec.Has(StageKind::kTrainHigh) && spec.low.empty() && !spec.Has(StageKind::kTrainLow))
    reader.Fail(root["stages"],
                "train-high needs a velocity controller: add a train-low stage "
                "or give 'low' / --low");
  if (root["config"])
    for (const auto& c : reader.StringList(root["config"], "config"))
      spec.configs.push_back(FileExists(c) ? AbsolutePath(c) : c);  // a preset name stays a name
  if (root["set"]) spec.sets = reader.StringList(root["set"], "set");
  spec.overrides = overrides;
  spec.overrides.data = spec.data;
  spec.overrides.low = spec.low;
  for (auto& c : spec.overrides.configs) c = FileExists(c) ? AbsolutePath(c) : c;
  spec.configs.insert(spec.configs.end(), spec.overrides.configs.begin(),
                      spec.overrides.configs.end());
  spec.sets.insert(spec.sets.end(), overrides.sets.begin(), overrides.sets.end());
  spec.seeds = {0};
  if (root["seeds"]) {
    RequireSeedList(reader, root["seeds"], "seeds", "episode seeds");
    spec.seeds.clear();
    for (const auto& s : reader.StringList(root["seeds"], "seeds"))
      spec.seeds.push_back(ParseIntegerAs("data.seed", s, path + ": seeds"));
  }
  if (root["train_seeds"]) ParseTrainSeeds(reader, root["train_seeds"], &spec);
  if (root["grid"]) ParseGrid(reader, root["grid"], &spec);
  if (root["points"]) {
    if (root["grid"]) reader.Fail(root["points"], "give either 'grid' or 'points', not both");
    ParsePoints(reader, root["points"], &spec);
  }
  if (spec.points.empty()) {  // no grid: one cell
    CheckSweepSize(reader, root["train_seeds"], spec, {1, false, "cell", ""});
    spec.points.push_back({});
  }
  CheckLowKeys(reader, root, spec);
  if (!spec.train_seeds.empty()) {
    // Every other way to give train-high a seed would override the runs' own.
    for (const char* key : {"high.train.seed", "train-high.seed"})
      if (std::find(spec.keys.begin(), spec.keys.end(), key) != spec.keys.end())
        reader.Fail(root["train_seeds"], std::string("'train_seeds' and a grid key ") + key +
                                             " both set the training seed; keep one "
                                             "(train_seeds makes one cell fly every run)");
    for (const auto& [flag, value] : spec.Find(StageKind::kTrainHigh)->flags)
      if (flag == "seed")
        reader.Fail(root["train_seeds"],
                    "'train_seeds' and the train-high flag 'seed' both set the training seed; "
                    "keep one");
  }
  for (const SweepPoint& point : spec.points) {
    CheckInterrupt();
    CheckPoint(reader, root["grid"] ? root["grid"] : root["points"], spec, point);
  }
  return spec;
}

Config CellConfig(const SweepSpec& spec, const SweepPoint& point) {
  std::vector<std::string> sets = spec.sets;
  for (const auto& s : PointSets(point)) sets.push_back(s);
  std::vector<std::string> files = spec.configs;
  if (!spec.city_preset.empty() && spec.data.empty()) files.insert(files.begin(), spec.city_preset);
  const std::string base = JoinPath(spec.data, "config.yaml");
  if (!spec.data.empty() && FileExists(base)) return LoadConfigOver(base, files, sets);
  return LoadConfig(files, sets);
}

std::vector<std::string> PointSets(const SweepPoint& point) {
  std::vector<std::string> sets;
  StageKind kind;
  std::string flag;
  for (const auto& [key, value] : point)
    if (!SplitStageFlag(key, &kind, &flag)) sets.push_back(key + "=" + value);
  return sets;
}

std::vector<std::pair<std::string, std::string>> StageFlags(const Stage& stage,
                                                            const SweepPoint& point) {
  std::vector<std::pair<std::string, std::string>> flags = stage.flags;
  StageKind kind;
  std::string flag;
  for (const auto& [key, value] : point) {
    if (!SplitStageFlag(key, &kind, &flag) || kind != stage.kind) continue;
    std::erase_if(flags, [&](const auto& f) { return f.first == flag; });
    if (!value.empty()) flags.emplace_back(flag, value);
  }
  return flags;
}

bool IsShared(StageKind kind) {
  return kind == StageKind::kCity || kind == StageKind::kTuneSpeed || kind == StageKind::kTrainLow;
}

SweepPoint RelevantPart(StageKind kind, const SweepPoint& point) {
  SweepPoint part;
  for (const auto& entry : point) {
    StageKind flag_kind;
    std::string flag;
    if (SplitStageFlag(entry.first, &flag_kind, &flag)) {
      if (flag_kind == kind) part.push_back(entry);
      continue;
    }
    // reward.* is the dispatcher's macro reward (docs/model.md §12.1): Stage II only.
    const bool high = entry.first.rfind("high.", 0) == 0 || entry.first.rfind("reward.", 0) == 0;
    const bool low = entry.first.rfind("low.", 0) == 0;
    if (kind == StageKind::kTrainLow && high) continue;
    if ((kind == StageKind::kCity || kind == StageKind::kTuneSpeed) && (high || low)) continue;
    part.push_back(entry);
  }
  return part;
}

std::string CellName(size_t index) { return fmt::format("cell-{:04}", index); }

std::string PointText(const SweepPoint& point) {
  std::vector<std::string> parts;
  for (const auto& [key, value] : point) parts.push_back(key + "=" + value);
  return parts.empty() ? "(no grid)" : Join(parts, " ");
}

}  // namespace tsrl
