#include "core/sweep/sweep_cell.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <optional>

#include "core/sweep/stage_flags.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/folder_lock.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/sha256.h"
#include "core/util/strings.h"
#include "core/util/subprocess.h"

namespace tsrl {

namespace {

// Where a cell's stages read and write.
struct CellPaths {
  std::string data, low, tuned;
  std::vector<std::string> models;  // train-high's run, or its seed-<s> runs
};

// Which of a cell's stages run, and where their output goes: the whole cell into cell.log, or
// one training run (--train-seed) into a log of its own, since the cell's other runs may be
// training beside it.
struct CellRun {
  std::string log;
  std::optional<uint64_t> train_seed;  // set: the stages up to train-high, for this seed only
};

std::string SeedFolder(uint64_t seed) { return "seed-" + std::to_string(seed); }

// train-high's run folders in `dir`: dir itself, or dir/seed-<s> for each of the spec's
// train_seeds (docs/running.md §14).
std::vector<std::string> TrainingRuns(const SweepOptions& o, const std::string& dir) {
  if (o.spec.train_seeds.empty()) return {dir};
  std::vector<std::string> runs;
  for (uint64_t seed : o.spec.train_seeds) runs.push_back(JoinPath(dir, SeedFolder(seed)));
  return runs;
}

std::string StageDir(const SweepOptions& o, size_t index, const Stage& stage) {
  if (!IsShared(stage.kind)) return JoinPath(CellDir(o, index), StageName(stage.kind));
  const SweepPoint part = RelevantPart(stage.kind, o.spec.points[index]);
  std::string name = StageName(stage.kind);
  if (!part.empty()) name += "-" + Sha256Hex(PointText(part)).substr(0, 10);
  return JoinPath(JoinPath(o.out_dir, "shared"), name);
}

bool StageComplete(const Stage& stage, const std::string& dir) {
  if (RunStatus(dir) != "complete") return false;
  return stage.kind != StageKind::kCity || RunStatus(dir, "weather_") == "complete";
}

std::vector<std::string> ConfigArgs(const SweepOptions& o, const SweepPoint& point) {
  std::vector<std::string> args;
  for (const auto& c : o.spec.configs) args.insert(args.end(), {"--config", c});
  for (const auto& s : o.spec.sets) args.insert(args.end(), {"--set", s});
  for (const auto& s : PointSets(point)) args.insert(args.end(), {"--set", s});
  return args;
}

// A switch is given bare for `true` and left out for `false`.
void AddFlags(const Stage& stage, const SweepPoint& point, std::vector<std::string>* argv) {
  for (const auto& [flag, value] : StageFlags(stage, point)) {
    if (value == "false" && IsSwitchFlag(stage.kind, flag)) continue;
    argv->push_back("--" + flag);
    if (value != "true") argv->push_back(value);
  }
}

// The command lines of one stage (the city stage is two).
std::vector<std::vector<std::string>> StageCommands(const SweepOptions& o, const Stage& stage,
                                                    const SweepPoint& point, const std::string& dir,
                                                    const CellPaths& paths, const CellRun& run) {
  const std::vector<std::string> config = ConfigArgs(o, point);
  const std::string threads = std::to_string(o.threads);
  auto with_config = [&](std::vector<std::string> argv) {
    argv.insert(argv.end(), config.begin(), config.end());
    argv.insert(argv.end(), {"--threads", threads});
    AddFlags(stage, point, &argv);
    return argv;
  };
  switch (stage.kind) {
    case StageKind::kCity: {
      std::vector<std::string> preprocess = {o.tsrl, "preprocess", "--synthetic", "--out", dir};
      if (!o.spec.city_preset.empty())
        preprocess.insert(preprocess.end(), {"--config", o.spec.city_preset});
      return {with_config(preprocess),
              with_config({o.tsrl, "fetch-weather", "--synthetic", "--out", dir})};
    }
    case StageKind::kTuneSpeed:
      return {with_config({o.tsrl, "tune-speed", "--data", paths.data, "--out", dir})};
    case StageKind::kTrainLow:
      return {with_config({o.tsrl, "train-low", "--data", paths.data, "--out", dir, "--resume"})};
    case StageKind::kTrainHigh: {
      // One run per training seed; a finished one is not started again.
      std::vector<std::vector<std::string>> runs;
      const std::vector<std::string> folders = TrainingRuns(o, dir);
      for (size_t k = 0; k < folders.size(); ++k) {
        if (run.train_seed && o.spec.train_seeds[k] != *run.train_seed) continue;
        if (RunStatus(folders[k]) == "complete") {
          log::Info("training run {} is complete, reused", folders[k]);
          continue;
        }
        auto argv = with_config({o.tsrl, "train-high", "--data", paths.data, "--low", paths.low,
                                 "--out", folders[k], "--resume"});
        if (!o.spec.train_seeds.empty())
          argv.insert(argv.end(),
                      {"--set", "high.train.seed=" + std::to_string(o.spec.train_seeds[k])});
        runs.push_back(argv);
      }
      return runs;
    }
    case StageKind::kEval: {
      std::vector<std::string> seeds;
      for (int64_t s : o.spec.seeds) seeds.push_back(std::to_string(s));
      std::vector<std::string> argv = {o.tsrl,  "eval", "--data",  paths.data,
                                       "--out", dir,    "--seeds", Join(seeds, ",")};
      for (const auto& model : paths.models) argv.insert(argv.end(), {"--model", model});
      if (!paths.low.empty()) argv.insert(argv.end(), {"--low", paths.low});
      if (!paths.tuned.empty()) argv.insert(argv.end(), {"--tuned", paths.tuned});
      return {with_config(argv)};
    }
  }
  return {};
}

// The folder a stage command writes (its --out): a training run's own, for train-high's seeds.
std::string OutFolder(const std::vector<std::string>& argv) {
  for (size_t k = 0; k + 1 < argv.size(); ++k)
    if (argv[k] == "--out") return argv[k + 1];
  return "";
}

void RunStageCommands(const std::vector<std::vector<std::string>>& commands,
                      const std::string& label, const std::string& cell_log) {
  for (const auto& argv : commands) {
    log::Info("{}: {}", label, CommandLine(argv));
    const auto start = std::chrono::steady_clock::now();
    const int code = RunProcess(argv, cell_log);
    if (code != 0)
      throw RuntimeError(fmt::format("{} failed (exit {}); its output is in {}, its log in {}",
                                     label, code, cell_log, JoinPath(OutFolder(argv), "log.txt")));
    log::Info("{}: done in {}", label, TimeSince(start));
  }
}

// What the next stage reads from the one in `dir`.
void RecordOutput(const SweepOptions& o, StageKind kind, const std::string& dir, CellPaths* paths) {
  switch (kind) {
    case StageKind::kCity:
      paths->data = dir;
      break;
    case StageKind::kTuneSpeed:
      paths->tuned = dir;
      break;
    case StageKind::kTrainLow:
      paths->low = dir;
      break;
    case StageKind::kTrainHigh:
      paths->models = TrainingRuns(o, dir);
      break;
    case StageKind::kEval:
      break;
  }
}

void RunStage(const SweepOptions& o, size_t index, const Stage& stage, const std::string& dir,
              const CellRun& run, CellPaths* paths) {
  std::string label = CellName(index) + " " + StageName(stage.kind);
  if (run.train_seed && stage.kind == StageKind::kTrainHigh)
    label += " seed " + std::to_string(*run.train_seed);
  const SweepPoint point =
      IsShared(stage.kind) ? RelevantPart(stage.kind, o.spec.points[index]) : o.spec.points[index];
  FolderLock lock;
  if (IsShared(stage.kind)) {
    EnsureDirectory(JoinPath(o.out_dir, "shared"));
    lock = FolderLock::Await(dir + ".lock", "sweep " + label);
  }
  if (StageComplete(stage, dir))
    log::Info("{}: complete in {}, reused", label, dir);
  else
    RunStageCommands(StageCommands(o, stage, point, dir, *paths, run), label, run.log);
  RecordOutput(o, stage.kind, dir, paths);
}

// The grid values of the cell, as the spec gives them (formats §12).
std::string PointYaml(const SweepPoint& point) {
  YAML::Emitter out;
  out << YAML::Comment("the grid values of this cell (the resolved config is config.yaml)");
  out << YAML::BeginMap;
  for (const auto& [key, value] : point) out << YAML::Key << key << YAML::Value << value;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

// The cell's run folder and its stages; `*stage_dir` is the folder of the stage running, for
// the advice after an interrupt.
void RunCellStages(const SweepOptions& o, size_t index, std::string* stage_dir) {
  const std::string dir = CellDir(o, index);
  const bool resumed = FileExists(JoinPath(dir, "manifest.yaml"));
  RunFolderOptions cell = RunFolderOptions::InPlace(resumed);
  // This process's output, as the sweep or Slurm logs it, a stage `ablate --model` links in, and
  // training runs made ahead by `--train-seed`.
  cell.expected = {"cell.log", "slurm-*", "train-high", "train-seed-*"};
  // The cells of an ablation run under either front end: `tsrl ablate --cell`, or the `tsrl
  // sweep --cell` of its Slurm script and of the resume advice.
  cell.same_as = {"sweep", "ablate"};
  RunFolder folder(dir, CellConfig(o.spec, o.spec.points[index]), o.run, cell);
  WriteFileAtomically(JoinPath(dir, "point.yaml"), PointYaml(o.spec.points[index]));
  log::Info("{}: {}", CellName(index), PointText(o.spec.points[index]));
  CellPaths paths{o.spec.data, o.spec.low, "", {}};
  const CellRun run{JoinPath(dir, "cell.log"), std::nullopt};
  for (const Stage& stage : o.spec.stages) {
    *stage_dir = StageDir(o, index, stage);
    RunStage(o, index, stage, *stage_dir, run, &paths);
  }
  folder.Complete({{"cell", std::to_string(index)}});
}

// One training run of the cell. It takes no lock on the cell's folder, which the cell's other
// runs share: the run's own folder is train-high's, with its lock.
void RunTrainingRunStages(const SweepOptions& o, size_t index, uint64_t seed,
                          std::string* stage_dir) {
  const std::string dir = CellDir(o, index);
  EnsureDirectory(dir);
  log::Info("{} seed {}: {}", CellName(index), seed, PointText(o.spec.points[index]));
  CellPaths paths{o.spec.data, o.spec.low, "", {}};
  const CellRun run{JoinPath(dir, "train-seed-" + std::to_string(seed) + ".log"), seed};
  for (const Stage& stage : o.spec.stages) {
    // train-high reads the city and Stage I, not the tuned speeds.
    if (stage.kind == StageKind::kTuneSpeed || stage.kind == StageKind::kEval) continue;
    const std::string stage_folder = StageDir(o, index, stage);
    *stage_dir =
        stage.kind == StageKind::kTrainHigh ? TrainingRunDir(o, index, seed) : stage_folder;
    RunStage(o, index, stage, stage_folder, run, &paths);
  }
}

// Runs `body` for cell `index`; after an interrupt, the advice names the stage it stopped in
// and the command (`argv`) that resumes it.
template <typename Body>
void WithResumeAdvice(const SweepOptions& o, size_t index, const std::vector<std::string>& argv,
                      Body body) {
  std::string stage_dir;
  try {
    PrepareSweepFolder(o);  // may wait for another cell preparing a new folder
    body(&stage_dir);
  } catch (const Interrupted&) {
    // The cell's own run folder has no checkpoint: its stages do, and rerunning the cell
    // resumes them (`--resume` is the stages' flag, not the sweep's).
    SetInterruptAdvice(fmt::format(
        "{} is interrupted{}; its finished stages are kept and a training stage continues from "
        "its last checkpoint; resume with: {}",
        CellName(index), stage_dir.empty() ? "" : " in " + stage_dir, CommandLine(argv)));
    throw;
  }
}

}  // namespace

std::vector<std::string> SweepArgv(const SweepOptions& o) {
  std::vector<std::string> argv = {o.tsrl,  "sweep",   "--spec",    o.spec.path,
                                   "--out", o.out_dir, "--threads", std::to_string(o.threads)};
  if (!o.spec.data.empty()) argv.insert(argv.end(), {"--data", o.spec.data});
  if (!o.spec.low.empty()) argv.insert(argv.end(), {"--low", o.spec.low});
  for (const auto& c : o.spec.overrides.configs) argv.insert(argv.end(), {"--config", c});
  for (const auto& s : o.spec.overrides.sets) argv.insert(argv.end(), {"--set", s});
  if (o.spec.overrides.max_cells != kDefaultMaxCells)
    argv.insert(argv.end(), {"--max-cells", std::to_string(o.spec.overrides.max_cells)});
  return argv;
}

std::vector<std::string> CellArgv(const SweepOptions& o, const std::string& index) {
  std::vector<std::string> argv = SweepArgv(o);
  argv.insert(argv.end(), {"--cell", index});
  return argv;
}

std::string TrainingRunDir(const SweepOptions& o, size_t index, uint64_t seed) {
  return JoinPath(JoinPath(CellDir(o, index), StageName(StageKind::kTrainHigh)), SeedFolder(seed));
}

size_t ParseCellIndex(const std::string& text, size_t cells) {
  const std::optional<int64_t> index = ParseInt(text);
  if (!index || *index < 0 || uint64_t(*index) >= cells)
    throw UsageError(fmt::format("--cell {}: the sweep has {} cell(s), so --cell takes {}", text,
                                 cells, cells == 1 ? "0" : fmt::format("0 to {}", cells - 1)));
  return size_t(*index);
}

uint64_t ParseTrainSeed(const std::string& text, const SweepSpec& spec) {
  if (spec.train_seeds.empty())
    throw UsageError("--train-seed " + text +
                     ": the spec has no train_seeds (for ablate: --train-seeds), so each cell "
                     "has one training run; run the cell with --cell alone");
  const std::optional<int64_t> seed = ParseInt(text);
  for (uint64_t s : spec.train_seeds)
    if (seed && *seed >= 0 && uint64_t(*seed) == s) return s;
  std::vector<std::string> seeds;
  for (uint64_t s : spec.train_seeds) seeds.push_back(std::to_string(s));
  throw UsageError(
      fmt::format("--train-seed {}: the spec's train_seeds are {}", text, Join(seeds, ", ")));
}

void RunCell(const SweepOptions& o, size_t index) {
  (void)ParseCellIndex(std::to_string(index), o.spec.points.size());
  WithResumeAdvice(o, index, CellArgv(o, std::to_string(index)),
                   [&](std::string* stage_dir) { RunCellStages(o, index, stage_dir); });
}

void RunTrainingRun(const SweepOptions& o, size_t index, uint64_t seed) {
  (void)ParseCellIndex(std::to_string(index), o.spec.points.size());
  (void)ParseTrainSeed(std::to_string(seed), o.spec);
  std::vector<std::string> resume = CellArgv(o, std::to_string(index));
  resume.insert(resume.end(), {"--train-seed", std::to_string(seed)});
  WithResumeAdvice(o, index, resume, [&](std::string* stage_dir) {
    RunTrainingRunStages(o, index, seed, stage_dir);
  });
}

std::string TimeSince(std::chrono::steady_clock::time_point start) {
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const int s = int(seconds + 0.5);
  if (s >= 3600) return fmt::format("{}h{:02}m", s / 3600, s / 60 % 60);
  return fmt::format("{}m{:02}s", s / 60, s % 60);
}

}  // namespace tsrl
