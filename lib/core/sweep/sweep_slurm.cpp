#include "core/sweep/sweep_slurm.h"

#include <fmt/format.h>

#include <filesystem>

#include "core/config/run_folder.h"
#include "core/sweep/sweep_cell.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/strings.h"
#include "core/util/subprocess.h"

namespace tsrl {

namespace {

const char* const kTrainingScript = "sweep-train.sbatch";

// sbatch options the script sets itself; another value would break the sweep's layout.
const char* const kScriptOptions[] = {"array", "output", "chdir", "cpus-per-task", "ntasks"};

void RefuseLineBreak(const std::string& value, const std::string& option) {
  if (value.find_first_of("\n\r") != std::string::npos)
    throw UsageError(option +
                     ": a line break cannot be written into sweep.sbatch (the rest "
                     "would be a line of its own); give the value on one line");
}

// A value on an #SBATCH line as sbatch's own parser reads it (not the shell, for which the
// line is a comment): single or double quotes group characters, a backslash takes the next
// one literally, even inside quotes, and an unquoted # starts a comment.
std::string SbatchValue(const std::string& value, const std::string& option) {
  RefuseLineBreak(value, option);
  if (!value.empty() && value.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUV"
                                                "WXYZ0123456789-_./:=,+@%") == std::string::npos)
    return value;
  std::string quoted = "'";
  for (char c : value) {
    if (c == '\\' || c == '\'') quoted += '\\';
    quoted += c;
  }
  return quoted + "'";
}

// A path as literal text in a Slurm filename pattern, where % starts a replacement symbol and
// a backslash switches them off.
std::string PatternLiteral(const std::string& path, const std::string& option) {
  if (path.find('\\') != std::string::npos)
    throw UsageError(option + " " + path +
                     ": Slurm reads a backslash in an output path as 'no %-patterns'; choose a "
                     "path without one");
  std::string literal;
  for (char c : path) literal += c == '%' ? std::string("%%") : std::string(1, c);
  return literal;
}

// An --sbatch-arg: one option, `--name` or `--name=value`.
std::string SbatchExtra(const std::string& arg) {
  const std::string option = "--sbatch-arg '" + arg + "'";
  RefuseLineBreak(arg, "--sbatch-arg");
  const size_t equals = arg.find('=');
  const std::string name = arg.substr(0, equals);
  if (name.size() < 3 || name.rfind("--", 0) != 0 ||
      name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-",
                             2) != std::string::npos)
    throw UsageError(option +
                     ": give one sbatch option as --name or --name=value, e.g. "
                     "--account=lab");
  for (const char* own : kScriptOptions)
    if (name == std::string("--") + own)
      throw UsageError(option + ": the script sets " + name + " itself (docs/running.md §10.4)");
  if (equals == std::string::npos) return name;
  return name + "=" + SbatchValue(arg.substr(equals + 1), "--sbatch-arg");
}

// What differs between the cells' script and the training runs' one.
struct ArrayJob {
  std::string header;  // comment lines after the #! line
  std::string name_suffix;
  std::string array;
  std::string output;  // the log path pattern, a Slurm pattern (PatternLiteral'd folder)
  std::string body;    // the shell lines that run the task
};

std::string ScriptText(const SweepOptions& o, const SlurmOptions& slurm, const ArrayJob& job) {
  const std::string cwd = std::filesystem::current_path().string();
  std::string script = "#!/bin/bash\n" + job.header;
  auto line = [&](const std::string& option, const std::string& value) {
    script += "#SBATCH --" + option + "=" + value + "\n";
  };
  line("job-name",
       SbatchValue("tsrl-" + std::filesystem::path(o.out_dir).filename().string() + job.name_suffix,
                   "--out"));
  line("array", job.array);
  line("ntasks", "1");
  line("cpus-per-task", std::to_string(o.threads));
  line("output", SbatchValue(job.output, "--out"));
  line("chdir", SbatchValue(cwd, "the current directory " + cwd));
  if (!slurm.partition.empty()) line("partition", SbatchValue(slurm.partition, "--partition"));
  if (!slurm.time.empty()) line("time", SbatchValue(slurm.time, "--time"));
  if (!slurm.mem.empty()) line("mem", SbatchValue(slurm.mem, "--mem"));
  for (const auto& extra : slurm.extra) script += "#SBATCH " + SbatchExtra(extra) + "\n";
  return script + job.body;
}

// `exec` of the sweep's command (SweepArgv, every word quoted) followed by `options`, which
// the script writes itself: the array task's cell (and seed), expanded by the shell.
std::string ExecLine(const SweepOptions& o, const std::string& options) {
  std::vector<std::string> quoted;
  for (const auto& a : SweepArgv(o)) quoted.push_back(ShellQuote(a));
  return "exec " + Join(quoted, " ") + " " + options + "\n";
}

// Every input the scripts repeat (--spec, --out, --set, --config, --data, --low, the binary; a
// cell's command holds them all): a line break would end the comment it stands in and become a
// command.
void RefuseLineBreaks(const SweepOptions& o) {
  const std::vector<std::string> cell = CellArgv(o, "CELL");
  for (size_t k = 0; k < cell.size(); ++k)
    RefuseLineBreak(cell[k],
                    k > 0 && cell[k - 1].starts_with("--") ? cell[k - 1] : "the command line");
}

std::string ArrayText(const std::vector<size_t>& indices, const SlurmOptions& slurm) {
  std::vector<std::string> text;
  for (size_t i : indices) text.push_back(std::to_string(i));
  std::string array = Join(text, ",");
  if (slurm.max_parallel > 0) array += "%" + std::to_string(slurm.max_parallel);
  return array;
}

ArrayJob CellsJob(const SweepOptions& o, const SlurmOptions& slurm,
                  const std::vector<size_t>& cells, const std::string& path, bool after_training) {
  std::vector<std::string> collect = SweepArgv(o);
  collect.push_back("--collect");
  ArrayJob job;
  job.header =
      "# Written by tsrl sweep --emit slurm (docs/running.md §10.4): one array task per cell\n";
  job.header +=
      after_training
          ? "# not yet complete, after the training runs of " + std::string(kTrainingScript) +
                ": submit with\n# `sbatch --dependency=afterok:JOB --kill-on-invalid-dep=yes " +
                ShellQuote(path) + "`, JOB being that array's job id;\n"
          : "# not yet complete. Submit with `sbatch " + ShellQuote(path) + "`;\n";
  job.header += "# when the array is done: " + CommandLine(collect) + "\n";
  job.array = ArrayText(cells, slurm);
  job.output = PatternLiteral(o.out_dir, "--out") + "/cell-%4a/slurm-%A_%a.log";
  job.body = ExecLine(o, "--cell \"$SLURM_ARRAY_TASK_ID\"");
  return job;
}

// A training run not yet complete: its cell and its seed.
struct PendingRun {
  size_t cell;
  uint64_t seed;
};

// The training runs of the pending cells that are not complete.
std::vector<PendingRun> PendingTrainingRuns(const SweepOptions& o,
                                            const std::vector<size_t>& cells) {
  std::vector<PendingRun> runs;
  for (size_t cell : cells)
    for (uint64_t seed : o.spec.train_seeds)
      if (RunStatus(TrainingRunDir(o, cell, seed)) != "complete") runs.push_back({cell, seed});
  return runs;
}

// Array task i runs the i-th pending run, listed in the script (so the indices stay below the
// number of runs, under Slurm's MaxArraySize); an index that is not one of them stops the task
// (exit 2) rather than reading as 0 in bash's arithmetic.
ArrayJob TrainingJob(const SweepOptions& o, const SlurmOptions& slurm,
                     const std::vector<PendingRun>& runs) {
  std::vector<std::string> cells, seeds;
  for (const auto& run : runs) {
    cells.push_back(std::to_string(run.cell));
    seeds.push_back(std::to_string(run.seed));
  }
  const std::string n = std::to_string(runs.size());
  ArrayJob job;
  job.header =
      "# Written by tsrl sweep --emit slurm (docs/running.md §10.4): one array task per training\n"
      "# run not yet complete, task i training cell cells[i] with the seed seeds[i];\n"
      "# sweep.sbatch's array evaluates the runs once this array is done.\n";
  job.name_suffix = "-train";
  job.array = "0-" + std::to_string(runs.size() - 1);
  if (slurm.max_parallel > 0) job.array += "%" + std::to_string(slurm.max_parallel);
  job.output = PatternLiteral(o.out_dir, "--out") + "/slurm-train/slurm-%A_%a.log";
  job.body = "cells=(" + Join(cells, " ") + ")\nseeds=(" + Join(seeds, " ") +
             ")\n"
             "task=${SLURM_ARRAY_TASK_ID-}\n"
             "if ! [[ $task =~ ^[0-9]+$ ]] || ((task >= " +
             n +
             ")); then\n"
             "  echo \"sweep-train.sbatch: SLURM_ARRAY_TASK_ID is '$task', not a task of its array "
             "(0 to " +
             std::to_string(runs.size() - 1) +
             "): submit the script with sbatch\" >&2\n"
             "  exit 2\n"
             "fi\n" +
             ExecLine(o, "--cell \"${cells[task]}\" --train-seed \"${seeds[task]}\"");
  return job;
}

}  // namespace

SlurmScripts EmitSlurm(const SweepOptions& o, const SlurmOptions& slurm) {
  const SweepStatus status = ReadSweepStatus(o);
  const std::vector<PendingRun> training = PendingTrainingRuns(o, status.pending);
  SlurmScripts paths{JoinPath(o.out_dir, "sweep.sbatch"), ""};
  // Both scripts are made before anything is written: each refuses a value it cannot hold.
  RefuseLineBreaks(o);
  const std::string cells =
      ScriptText(o, slurm, CellsJob(o, slurm, status.pending, paths.cells, !training.empty()));
  const std::string train =
      training.empty() ? "" : ScriptText(o, slurm, TrainingJob(o, slurm, training));
  PrepareSweepFolder(o);
  // A training script from before, once every run it lists is trained, would train nothing and
  // is not to be submitted again.
  const std::string training_path = JoinPath(o.out_dir, kTrainingScript);
  if (training.empty()) std::filesystem::remove(training_path);
  if (status.pending.empty())
    throw UsageError("every cell of " + o.out_dir + " is complete; nothing to submit (--collect)");
  for (size_t i : status.pending) {
    if (i % 256 == 0) CheckInterrupt();
    EnsureDirectory(CellDir(o, i));  // Slurm opens the task's output file before it starts
  }
  if (!training.empty()) {
    EnsureDirectory(JoinPath(o.out_dir, "slurm-train"));  // the array tasks' logs
    paths.training = training_path;
    WriteFileAtomically(paths.training, train);
  }
  WriteFileAtomically(paths.cells, cells);
  return paths;
}

std::string SubmitSlurm(const std::string& sbatch_path, const std::string& after) {
  std::vector<std::string> argv = {"sbatch", "--parsable"};
  if (!after.empty())
    argv.insert(argv.end(), {"--dependency=afterok:" + after, "--kill-on-invalid-dep=yes"});
  argv.push_back(sbatch_path);
  const ChildExit sbatch = RunCapturing(argv);
  const std::string out(Trim(sbatch.out)), err(Trim(sbatch.err));
  if (sbatch.code != 0)
    throw RuntimeError(fmt::format("sbatch {} failed (exit {}): {}", sbatch_path, sbatch.code,
                                   err.empty() ? out : err));
  const std::string job = out.substr(0, out.find(';'));  // "123;cluster" -> "123"
  if (!ParseInt(job)) throw RuntimeError("sbatch printed no job id: " + out + " " + err);
  return job;
}

}  // namespace tsrl
