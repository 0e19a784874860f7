#include "core/sweep/sweep_slurm.h"

#include <fmt/format.h>

#include <filesystem>

#include "core/sweep/sweep_cell.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/strings.h"
#include "core/util/subprocess.h"

namespace tsrl {

namespace {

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

std::string ScriptText(const SweepOptions& o, const SlurmOptions& slurm, const std::string& array,
                       const std::string& path) {
  // Every input the script repeats (--spec, --out, --set, --config, --data, --low, the binary;
  // a cell's command holds them all): a line break would end the comment it stands in and
  // become a command.
  const std::vector<std::string> cell = CellArgv(o, "CELL");
  for (size_t k = 0; k < cell.size(); ++k)
    RefuseLineBreak(cell[k],
                    k > 0 && cell[k - 1].starts_with("--") ? cell[k - 1] : "the command line");
  const std::string cwd = std::filesystem::current_path().string();
  std::vector<std::string> collect = SweepArgv(o);
  collect.push_back("--collect");
  std::string script = "#!/bin/bash\n";
  script +=
      "# Written by tsrl sweep --emit slurm (docs/running.md §10.4): one array task per cell\n"
      "# not yet complete. Submit with `sbatch " +
      ShellQuote(path) + "`;\n# when the array is done: " + CommandLine(collect) + "\n";
  auto line = [&](const std::string& option, const std::string& value) {
    script += "#SBATCH --" + option + "=" + value + "\n";
  };
  line("job-name",
       SbatchValue("tsrl-" + std::filesystem::path(o.out_dir).filename().string(), "--out"));
  line("array", array);
  line("ntasks", "1");
  line("cpus-per-task", std::to_string(o.threads));
  line("output",
       SbatchValue(PatternLiteral(o.out_dir, "--out") + "/cell-%4a/slurm-%A_%a.log", "--out"));
  line("chdir", SbatchValue(cwd, "the current directory " + cwd));
  if (!slurm.partition.empty()) line("partition", SbatchValue(slurm.partition, "--partition"));
  if (!slurm.time.empty()) line("time", SbatchValue(slurm.time, "--time"));
  if (!slurm.mem.empty()) line("mem", SbatchValue(slurm.mem, "--mem"));
  for (const auto& extra : slurm.extra) script += "#SBATCH " + SbatchExtra(extra) + "\n";
  std::vector<std::string> quoted;
  for (const auto& a : cell)
    quoted.push_back(a == "CELL" ? "\"$SLURM_ARRAY_TASK_ID\"" : ShellQuote(a));
  return script + "exec " + Join(quoted, " ") + "\n";
}

}  // namespace

std::string EmitSlurm(const SweepOptions& o, const SlurmOptions& slurm) {
  const SweepStatus status = ReadSweepStatus(o);
  std::vector<std::string> indices;
  for (size_t i : status.pending) indices.push_back(std::to_string(i));
  std::string array = Join(indices, ",");
  if (slurm.max_parallel > 0) array += "%" + std::to_string(slurm.max_parallel);
  const std::string path = JoinPath(o.out_dir, "sweep.sbatch");
  const std::string script = ScriptText(o, slurm, array, path);  // refuses before any write
  PrepareSweepFolder(o);
  if (status.pending.empty())
    throw UsageError("every cell of " + o.out_dir + " is complete; nothing to submit (--collect)");
  for (size_t i : status.pending) {
    if (i % 256 == 0) CheckInterrupt();
    EnsureDirectory(CellDir(o, i));  // Slurm opens the task's output file before it starts
  }
  WriteFileAtomically(path, script);
  return path;
}

std::string SubmitSlurm(const std::string& sbatch_path) {
  const ChildExit sbatch = RunCapturing({"sbatch", "--parsable", sbatch_path});
  const std::string out(Trim(sbatch.out)), err(Trim(sbatch.err));
  if (sbatch.code != 0)
    throw RuntimeError(fmt::format("sbatch {} failed (exit {}): {}", sbatch_path, sbatch.code,
                                   err.empty() ? out : err));
  const std::string job = out.substr(0, out.find(';'));  // "123;cluster" -> "123"
  if (!ParseInt(job)) throw RuntimeError("sbatch printed no job id: " + out + " " + err);
  return job;
}

}  // namespace tsrl
