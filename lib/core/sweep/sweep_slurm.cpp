#include "core/sweep/sweep_slurm.h"

#include <fmt/format.h>

#include <filesystem>
#include <map>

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

// `argv` as a shell command, with each word equal to a key of `raw` given as its value instead
// (the array task's index, unquoted so that the shell expands it).
std::string ShellCommand(const std::vector<std::string>& argv,
                         const std::map<std::string, std::string>& raw) {
  std::vector<std::string> quoted;
  for (const auto& a : argv) quoted.push_back(raw.count(a) ? raw.at(a) : ShellQuote(a));
  return Join(quoted, " ");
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
  job.header += after_training
                    ? "# not yet complete, after the training runs of " +
                          std::string(kTrainingScript) +
                          ": submit with\n# `sbatch --dependency=afterok:JOB " + ShellQuote(path) +
                          "`, JOB being that array's job id;\n"
                    : "# not yet complete. Submit with `sbatch " + ShellQuote(path) + "`;\n";
  job.header += "# when the array is done: " + CommandLine(collect) + "\n";
  job.array = ArrayText(cells, slurm);
  job.output = PatternLiteral(o.out_dir, "--out") + "/cell-%4a/slurm-%A_%a.log";
  job.body =
      "exec " + ShellCommand(CellArgv(o, "CELL"), {{"CELL", "\"$SLURM_ARRAY_TASK_ID\""}}) + "\n";
  return job;
}

// Array task i runs cell i / n's training run for the spec's (i % n)-th seed, n seeds.
ArrayJob TrainingJob(const SweepOptions& o, const SlurmOptions& slurm,
                     const std::vector<size_t>& tasks) {
  std::vector<std::string> seeds;
  for (uint64_t seed : o.spec.train_seeds) seeds.push_back(std::to_string(seed));
  const std::string n = std::to_string(seeds.size());
  ArrayJob job;
  job.header =
      "# Written by tsrl sweep --emit slurm (docs/running.md §10.4): one array task per training\n"
      "# run not yet complete; task i is cell i / " +
      n + "'s run for the training seed seeds[i % " + n +
      "].\n# sweep.sbatch's array evaluates the runs once this array is done.\n";
  job.name_suffix = "-train";
  job.array = ArrayText(tasks, slurm);
  job.output = PatternLiteral(o.out_dir, "--out") + "/slurm-train/slurm-%A_%a.log";
  job.body = "seeds=(" + Join(seeds, " ") + ")\n" + "exec " +
             ShellCommand(TrainingRunArgv(o, "CELL", "SEED"),
                          {{"CELL", "\"$((SLURM_ARRAY_TASK_ID / " + n + "))\""},
                           {"SEED", "\"${seeds[SLURM_ARRAY_TASK_ID % " + n + "]}\""}}) +
             "\n";
  return job;
}

// The training runs of the pending cells that are not complete, as training-array indices.
std::vector<size_t> PendingTrainingRuns(const SweepOptions& o, const std::vector<size_t>& cells) {
  std::vector<size_t> tasks;
  const size_t n = o.spec.train_seeds.size();
  for (size_t cell : cells)
    for (size_t k = 0; k < n; ++k)
      if (RunStatus(TrainingRunDir(o, cell, o.spec.train_seeds[k])) != "complete")
        tasks.push_back(cell * n + k);
  return tasks;
}

}  // namespace

SlurmScripts EmitSlurm(const SweepOptions& o, const SlurmOptions& slurm) {
  const SweepStatus status = ReadSweepStatus(o);
  const std::vector<size_t> training = PendingTrainingRuns(o, status.pending);
  SlurmScripts paths{JoinPath(o.out_dir, "sweep.sbatch"), ""};
  // Both scripts are made before anything is written: each refuses a value it cannot hold.
  RefuseLineBreaks(o);
  const std::string cells =
      ScriptText(o, slurm, CellsJob(o, slurm, status.pending, paths.cells, !training.empty()));
  const std::string train =
      training.empty() ? "" : ScriptText(o, slurm, TrainingJob(o, slurm, training));
  PrepareSweepFolder(o);
  if (status.pending.empty())
    throw UsageError("every cell of " + o.out_dir + " is complete; nothing to submit (--collect)");
  for (size_t i : status.pending) {
    if (i % 256 == 0) CheckInterrupt();
    EnsureDirectory(CellDir(o, i));  // Slurm opens the task's output file before it starts
  }
  const std::string training_path = JoinPath(o.out_dir, kTrainingScript);
  if (!training.empty()) {
    EnsureDirectory(JoinPath(o.out_dir, "slurm-train"));  // the array tasks' logs
    paths.training = training_path;
    WriteFileAtomically(paths.training, train);
  } else {
    // Every run is trained: a script left from before would train nothing and is not to be
    // submitted.
    std::filesystem::remove(training_path);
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
