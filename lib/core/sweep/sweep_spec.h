#pragma once
// A sweep: a set of config points, each run through the same stages (docs/running.md §10).
//
// The spec YAML names the city folder (or a synthetic city to make), the stages each cell runs
// with their own flags, config files and `--set`s shared by every cell, the evaluation seeds,
// and the points: the full product of `grid` (dotted config keys with value lists) and/or an
// explicit list of `points`. Every key and value is checked against the config schema when the
// spec is read, before anything runs.

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/config/config.h"

namespace tsrl {

// The stages a cell can run, in the order they run. `city` makes a synthetic city folder
// (preprocess --synthetic and fetch-weather --synthetic); `tune-speed`, `train-low`,
// `train-high` and `eval` are the subcommands of the same name.
enum class StageKind { kCity, kTuneSpeed, kTrainLow, kTrainHigh, kEval };

struct Stage {
  StageKind kind;
  // Flags passed through to the subcommand, in spec order: {"baseline", "SFG,DFG"} becomes
  // `--baseline SFG,DFG`; a `true` value is a bare flag.
  std::vector<std::pair<std::string, std::string>> flags;
};

const char* StageName(StageKind kind);

// One assignment of the grid keys, in key order. A key is a dotted config key, or
// `<stage>.<flag>` to vary one flag of a stage (e.g. `train-high.variant: [tsrl, wo-sd]`; an
// empty value leaves the flag out).
using SweepPoint = std::vector<std::pair<std::string, std::string>>;

// The most cells a spec may have unless --max-cells allows more (docs/running.md §10.1): a
// typo such as a long list under the wrong key should not start thousands of runs.
constexpr size_t kDefaultMaxCells = 1000;

struct SweepOverrides {
  std::string data, low;                   // --data, --low: replace the spec's
  std::vector<std::string> configs, sets;  // --config, --set: added after the spec's
  size_t max_cells = kDefaultMaxCells;     // --max-cells
};

struct SweepSpec {
  std::string path;         // the spec file, as given
  std::string text;         // its content (recorded in the sweep folder, compared on rerun)
  std::string data;         // city folder, "" when a `city` stage makes it (absolute)
  std::string low;          // an existing train-low folder instead of the train-low stage
  std::string city_preset;  // the `city` stage's preset, e.g. "hangzhou"
  std::vector<std::string> configs;  // config files for every stage (absolute)
  std::vector<std::string> sets;     // key=value for every stage
  std::vector<int64_t> seeds;        // evaluation seeds
  // Training seeds: each cell's train-high runs once per seed (train-high/seed-<s>) and its
  // eval flies every run (docs/running.md §14); empty: one run with the config's seed.
  std::vector<uint64_t> train_seeds;
  std::vector<Stage> stages;       // in running order
  std::vector<std::string> keys;   // the grid's keys, in the order of the CSV columns
  std::vector<SweepPoint> points;  // one per cell, cell i = points[i]
  SweepOverrides overrides;        // what the command line added (passed on to every cell)

  bool Has(StageKind kind) const;
  const Stage* Find(StageKind kind) const;
};

// Reads and checks a spec: unknown or repeated fields, stages or stage flags, a stage flag's
// value its subcommand would refuse (core/sweep/stage_flags.h), a grid key the config schema
// lacks, a value it rejects, a flag the sweep sets itself (--out, --data, ...), more cells than
// `overrides.max_cells` all throw UsageError naming the file, the line and the key. Checking
// every point takes a while for a large grid; a SIGINT, SIGTERM or SIGHUP stops it (Interrupted).
SweepSpec LoadSweepSpec(const std::string& path, const SweepOverrides& overrides = {});

// The config cell `point` runs with (spec configs, spec sets, then the point's values), over
// the city folder's config.yaml when it exists.
Config CellConfig(const SweepSpec& spec, const SweepPoint& point);

// "key=value" for every config key of the point.
std::vector<std::string> PointSets(const SweepPoint& point);
// The flags a point gives stage `kind` (its `<stage>.<flag>` keys), over the spec's own.
std::vector<std::pair<std::string, std::string>> StageFlags(const Stage& stage,
                                                            const SweepPoint& point);

// The keys of the point a stage's outputs depend on (docs/running.md §10.3): the city and
// tune-speed stages ignore `low.*` and the Stage II keys (`high.*`, `reward.*`), train-low
// ignores the Stage II keys; train-high and eval depend on everything. A stage flag key belongs
// to its stage only. Cells whose points agree on those keys share the stage's outputs.
SweepPoint RelevantPart(StageKind kind, const SweepPoint& point);
bool IsShared(StageKind kind);

// "cell-0007".
std::string CellName(size_t index);
// "key=value key=value", or "(no grid)", for log lines and tables.
std::string PointText(const SweepPoint& point);

}  // namespace tsrl
