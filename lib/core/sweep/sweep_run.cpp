#include "core/sweep/sweep_run.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <thread>

#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/folder_lock.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/sha256.h"
#include "core/util/strings.h"
#include "core/util/subprocess.h"

namespace tsrl {

namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string FormatDuration(double seconds) {
  const int s = int(seconds + 0.5);
  char text[32];
  if (s >= 3600)
    std::snprintf(text, sizeof text, "%dh%02dm", s / 3600, s / 60 % 60);
  else
    std::snprintf(text, sizeof text, "%dm%02ds", s / 60, s % 60);
  return text;
}

std::string CellDir(const SweepOptions& o, size_t index) {
  return JoinPath(o.out_dir, CellName(index));
}

std::string PointText(const SweepPoint& point) {
  std::vector<std::string> parts;
  for (const auto& [key, value] : point) parts.push_back(key + "=" + value);
  return parts.empty() ? "(no grid)" : Join(parts, " ");
}

// What a cell needs besides the spec: written by the first command on the folder, compared by
// every later one, so a sweep folder never mixes two experiments.
std::string InputsYaml(const SweepOptions& o) {
  std::string text = "data: \"" + o.spec.data + "\"\nlow: \"" + o.spec.low +
                     "\"\nthreads: " + std::to_string(o.threads) + "\nconfig:\n";
  for (const auto& c : o.spec.overrides.configs) text += "  - \"" + c + "\"\n";
  text += "set:\n";
  for (const auto& s : o.spec.overrides.sets) text += "  - \"" + s + "\"\n";
  return text;
}

void PrepareSweepFolder(const SweepOptions& o) {
  EnsureDirectory(o.out_dir);
  const std::string spec_copy = JoinPath(o.out_dir, "spec.yaml");
  const std::string inputs = JoinPath(o.out_dir, "inputs.yaml");
  if (FileExists(spec_copy)) {
    if (ReadFile(spec_copy) != o.spec.text)
      throw UsageError(o.out_dir + " holds a sweep of another spec (its spec.yaml differs from " +
                       o.spec.path + "); choose another --out");
    if (FileExists(inputs) && ReadFile(inputs) != InputsYaml(o))
      throw UsageError(o.out_dir +
                       " was run with other --data, --low, --threads, --config or --set (see " +
                       inputs + "); use the same ones or choose another --out");
  }
  WriteFileAtomically(spec_copy, o.spec.text);
  WriteFileAtomically(inputs, InputsYaml(o));
}

// An exclusive flock held while a shared stage is checked and made; other cells wait for it.
class WaitingLock {
 public:
  explicit WaitingLock(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw RuntimeError("cannot open '" + path + "': " + std::strerror(errno));
    while (::flock(fd_, LOCK_EX) != 0) {
      if (errno != EINTR) throw RuntimeError("cannot lock '" + path + "': " + std::strerror(errno));
      CheckInterrupt();
    }
  }
  ~WaitingLock() { ::close(fd_); }
  WaitingLock(const WaitingLock&) = delete;
  WaitingLock& operator=(const WaitingLock&) = delete;

 private:
  int fd_ = -1;
};

// Where a cell's stages read and write.
struct CellPaths {
  std::string data, low, tuned, model;
};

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

void AddFlags(const Stage& stage, const SweepPoint& point, std::vector<std::string>* argv) {
  for (const auto& [flag, value] : StageFlags(stage, point)) {
    argv->push_back("--" + flag);
    if (value != "true") argv->push_back(value);
  }
}

// The command lines of one stage (the city stage is two).
std::vector<std::vector<std::string>> StageCommands(const SweepOptions& o, const Stage& stage,
                                                    const SweepPoint& point, const std::string& dir,
                                                    const CellPaths& paths) {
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
    case StageKind::kTrainHigh:
      return {with_config({o.tsrl, "train-high", "--data", paths.data, "--low", paths.low, "--out",
                           dir, "--resume"})};
    case StageKind::kEval: {
      std::vector<std::string> seeds;
      for (int64_t s : o.spec.seeds) seeds.push_back(std::to_string(s));
      std::vector<std::string> argv = {o.tsrl,  "eval", "--data",  paths.data,
                                       "--out", dir,    "--seeds", Join(seeds, ",")};
      if (!paths.model.empty()) argv.insert(argv.end(), {"--model", paths.model});
      if (!paths.low.empty()) argv.insert(argv.end(), {"--low", paths.low});
      if (!paths.tuned.empty()) argv.insert(argv.end(), {"--tuned", paths.tuned});
      return {with_config(argv)};
    }
  }
  return {};
}

void RunStageCommands(const std::vector<std::vector<std::string>>& commands,
                      const std::string& label, const std::string& dir,
                      const std::string& cell_log) {
  for (const auto& argv : commands) {
    log::Info("{}: {}", label, CommandLine(argv));
    const auto start = Clock::now();
    const int code = RunProcess(argv, cell_log);
    if (code != 0)
      throw RuntimeError(label + " failed (exit " + std::to_string(code) + "); its output is in " +
                         cell_log + ", its log in " + JoinPath(dir, "log.txt"));
    log::Info("{}: done in {}", label, FormatDuration(SecondsSince(start)));
  }
}

void RunStage(const SweepOptions& o, size_t index, const Stage& stage, CellPaths* paths) {
  const std::string dir = StageDir(o, index, stage);
  const std::string label = CellName(index) + " " + StageName(stage.kind);
  const std::string cell_log = JoinPath(CellDir(o, index), "cell.log");
  const SweepPoint point =
      IsShared(stage.kind) ? RelevantPart(stage.kind, o.spec.points[index]) : o.spec.points[index];
  std::unique_ptr<WaitingLock> lock;
  if (IsShared(stage.kind)) {
    EnsureDirectory(JoinPath(o.out_dir, "shared"));
    lock = std::make_unique<WaitingLock>(dir + ".lock");
  }
  if (StageComplete(stage, dir)) {
    log::Info("{}: complete in {}, reused", label, dir);
  } else {
    RunStageCommands(StageCommands(o, stage, point, dir, *paths), label, dir, cell_log);
  }
  switch (stage.kind) {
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
      paths->model = dir;
      break;
    case StageKind::kEval:
      break;
  }
}

std::string PointYaml(const SweepPoint& point) {
  std::string text = "# the grid values of this cell (the resolved config is config.yaml)\n";
  if (point.empty()) text += "{}\n";
  for (const auto& [key, value] : point) text += key + ": " + value + "\n";
  return text;
}

std::vector<std::string> CellArgv(const SweepOptions& o, const std::string& index) {
  std::vector<std::string> argv = {
      o.tsrl,    "sweep",  "--spec", o.spec.path, "--out",
      o.out_dir, "--cell", index,    "--threads", std::to_string(o.threads)};
  if (!o.spec.data.empty()) argv.insert(argv.end(), {"--data", o.spec.data});
  if (!o.spec.low.empty()) argv.insert(argv.end(), {"--low", o.spec.low});
  for (const auto& c : o.spec.overrides.configs) argv.insert(argv.end(), {"--config", c});
  for (const auto& s : o.spec.overrides.sets) argv.insert(argv.end(), {"--set", s});
  return argv;
}

// The columns of eval's summary.csv a sweep row carries (docs/formats.md §6.2).
const std::vector<std::string> kSummaryColumns = {
    "city",         "method",        "uavs",
    "profit_mean",  "profit_std",    "delta_vs_best_baseline",
    "delta_ci_low", "delta_ci_high", "decision_ms",
    "days",         "seeds"};

}  // namespace

SweepStatus ReadSweepStatus(const SweepOptions& o) {
  SweepStatus status;
  status.cells = o.spec.points.size();
  for (size_t i = 0; i < status.cells; ++i) {
    if (RunStatus(CellDir(o, i)) == "complete")
      ++status.complete;
    else
      status.pending.push_back(i);
  }
  return status;
}

void RunCell(const SweepOptions& o, size_t index) {
  if (index >= o.spec.points.size())
    throw UsageError("--cell " + std::to_string(index) + ": the sweep has " +
                     std::to_string(o.spec.points.size()) + " cells (0-" +
                     std::to_string(o.spec.points.size() - 1) + ")");
  PrepareSweepFolder(o);
  const std::string dir = CellDir(o, index);
  const bool resumed = FileExists(JoinPath(dir, "manifest.yaml"));
  RunFolderOptions cell = RunFolderOptions::InPlace(resumed);
  // This process's output, as the sweep or Slurm logs it, and a stage `ablate --model` links in.
  cell.expected = {"cell.log", "slurm-*", "train-high"};
  RunFolder folder(dir, CellConfig(o.spec, o.spec.points[index]), o.run, cell);
  WriteFileAtomically(JoinPath(dir, "point.yaml"), PointYaml(o.spec.points[index]));
  log::Info("{}: {}", CellName(index), PointText(o.spec.points[index]));
  CellPaths paths{o.spec.data, o.spec.low, "", ""};
  for (const Stage& stage : o.spec.stages) RunStage(o, index, stage, &paths);
  folder.Complete({{"cell", std::to_string(index)}});
}

SweepRunResult RunSweepLocally(const SweepOptions& o, int jobs) {
  const auto start = Clock::now();
  FolderLock lock(o.out_dir, "sweep");  // one sweep process per folder; cells lock their own
  PrepareSweepFolder(o);
  const SweepStatus status = ReadSweepStatus(o);
  SweepRunResult result;
  result.skipped = status.complete;
  log::Info("{} cells: {} complete, {} to run, {} at a time ({} thread(s) each)", status.cells,
            status.complete, status.pending.size(), jobs, o.threads);
  std::map<pid_t, std::pair<size_t, Clock::time_point>> running;
  size_t next = 0, finished = 0;
  while (next < status.pending.size() || !running.empty()) {
    while (int(running.size()) < jobs && next < status.pending.size()) {
      const size_t cell = status.pending[next++];
      EnsureDirectory(CellDir(o, cell));
      const pid_t pid =
          StartProcess(CellArgv(o, std::to_string(cell)), JoinPath(CellDir(o, cell), "cell.log"));
      running[pid] = {cell, Clock::now()};
    }
    int wait_status = 0;
    const pid_t pid = ::waitpid(-1, &wait_status, WNOHANG);
    if (pid > 0 && running.count(pid)) {
      const auto [cell, started] = running[pid];
      running.erase(pid);
      const int code = ExitCodeOf(wait_status);
      ++finished;
      if (code == 0) {
        ++result.ran;
        log::Info("{} done in {} ({}/{}): {}", CellName(cell),
                  FormatDuration(SecondsSince(started)), finished, status.pending.size(),
                  PointText(o.spec.points[cell]));
      } else {
        result.failed.push_back(cell);
        log::Warn("{} failed (exit {}) after {} ({}/{}); see {}", CellName(cell), code,
                  FormatDuration(SecondsSince(started)), finished, status.pending.size(),
                  JoinPath(CellDir(o, cell), "cell.log"));
      }
      continue;
    }
    if (InterruptRequested()) {
      for (const auto& entry : running) ::kill(entry.first, InterruptSignal());
      for (const auto& entry : running)
        while (::waitpid(entry.first, &wait_status, 0) < 0 && errno == EINTR) {
        }
      SetInterruptAdvice("rerun the same command; complete cells are skipped");
      CheckInterrupt();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  result.seconds = SecondsSince(start);
  return result;
}

CollectResult CollectSweep(const SweepOptions& o) {
  CollectResult result;
  result.csv_path = JoinPath(o.out_dir, "sweep.csv");
  std::vector<std::string> header = {"cell"};
  header.insert(header.end(), o.spec.keys.begin(), o.spec.keys.end());
  const bool has_eval = o.spec.Has(StageKind::kEval);
  if (has_eval) header.insert(header.end(), kSummaryColumns.begin(), kSummaryColumns.end());
  std::string csv = CsvHeader(header);
  char line[256];
  for (size_t i = 0; i < o.spec.points.size(); ++i) {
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
    const std::vector<size_t> columns = RequireColumns(reader, kSummaryColumns);
    while (reader.Next()) {
      CsvLine row = prefix;
      for (size_t c : columns) row.Add(reader.field(c));
      csv += row.Finish();
      ++result.rows;
      std::snprintf(line, sizeof line, "%-10s %-40s %-14.*s %4.*s  %10.*s  %9.*s\n",
                    CellName(i).c_str(), PointText(o.spec.points[i]).substr(0, 40).c_str(),
                    int(reader.field(columns[1]).size()), reader.field(columns[1]).data(),
                    int(reader.field(columns[2]).size()), reader.field(columns[2]).data(),
                    int(reader.field(columns[3]).size()), reader.field(columns[3]).data(),
                    int(reader.field(columns[5]).size()), reader.field(columns[5]).data());
      result.table += line;
    }
  }
  if (!result.table.empty()) {
    std::snprintf(line, sizeof line, "%-10s %-40s %-14s %4s  %10s  %9s\n", "cell", "point",
                  "method", "uavs", "profit", "delta");
    result.table = line + result.table;
  }
  WriteFileAtomically(result.csv_path, csv);
  return result;
}

std::string EmitSlurm(const SweepOptions& o, const SlurmOptions& slurm) {
  PrepareSweepFolder(o);
  const SweepStatus status = ReadSweepStatus(o);
  if (status.pending.empty())
    throw UsageError("every cell of " + o.out_dir + " is complete; nothing to submit (--collect)");
  std::vector<std::string> indices;
  for (size_t i : status.pending) {
    indices.push_back(std::to_string(i));
    EnsureDirectory(CellDir(o, i));  // Slurm opens the output file before the task starts
  }
  std::string array = Join(indices, ",");
  if (slurm.max_parallel > 0) array += "%" + std::to_string(slurm.max_parallel);
  std::string script = "#!/bin/bash\n";
  script +=
      "# Written by tsrl sweep --emit slurm (docs/running.md §10.4): one array task per cell\n";
  script += "# not yet complete. Submit with `sbatch " + JoinPath(o.out_dir, "sweep.sbatch") +
            "`;\n# when the array is done: tsrl sweep --spec " + ShellQuote(o.spec.path) +
            " --out " + ShellQuote(o.out_dir) + " --collect\n";
  script +=
      "#SBATCH --job-name=tsrl-" + std::filesystem::path(o.out_dir).filename().string() + "\n";
  script += "#SBATCH --array=" + array + "\n";
  script += "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=" + std::to_string(o.threads) + "\n";
  script += "#SBATCH --output=" + JoinPath(o.out_dir, "cell-%4a/slurm-%A_%a.log") + "\n";
  script += "#SBATCH --chdir=" + std::filesystem::current_path().string() + "\n";
  if (!slurm.partition.empty()) script += "#SBATCH --partition=" + slurm.partition + "\n";
  if (!slurm.time.empty()) script += "#SBATCH --time=" + slurm.time + "\n";
  if (!slurm.mem.empty()) script += "#SBATCH --mem=" + slurm.mem + "\n";
  for (const auto& extra : slurm.extra) script += "#SBATCH " + extra + "\n";
  std::vector<std::string> argv = CellArgv(o, "CELL");
  std::vector<std::string> quoted;
  for (const auto& a : argv)
    quoted.push_back(a == "CELL" ? "\"$SLURM_ARRAY_TASK_ID\"" : ShellQuote(a));
  script += "exec " + Join(quoted, " ") + "\n";
  const std::string path = JoinPath(o.out_dir, "sweep.sbatch");
  WriteFileAtomically(path, script);
  return path;
}

std::string SubmitSlurm(const std::string& sbatch_path) {
  const std::string command = "sbatch --parsable " + ShellQuote(sbatch_path) + " 2>&1";
  std::FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) throw RuntimeError("cannot run sbatch: " + std::string(std::strerror(errno)));
  std::string output;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe)) output += buffer;
  const int code = ExitCodeOf(::pclose(pipe));
  std::string trimmed(Trim(output));
  if (code != 0)
    throw RuntimeError("sbatch " + sbatch_path + " failed (exit " + std::to_string(code) +
                       "): " + trimmed);
  const std::string job = trimmed.substr(0, trimmed.find(';'));  // "123;cluster" -> "123"
  if (!ParseInt(job)) throw RuntimeError("sbatch printed no job id: " + trimmed);
  return job;
}

}  // namespace tsrl
