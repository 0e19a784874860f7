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

std::string ScriptText(const SweepOptions& o, const SlurmOptions& slurm, const std::string& array,
                       const std::string& path) {
  std::string script = "#!/bin/bash\n";
  script +=
      "# Written by tsrl sweep --emit slurm (docs/running.md §10.4): one array task per cell\n"
      "# not yet complete. Submit with `sbatch " +
      path + "`;\n# when the array is done: tsrl sweep --spec " + ShellQuote(o.spec.path) +
      " --out " + ShellQuote(o.out_dir) + " --collect\n";
  auto line = [&](const std::string& option, const std::string& value) {
    script += "#SBATCH --" + option + "=" + value + "\n";
  };
  line("job-name", "tsrl-" + std::filesystem::path(o.out_dir).filename().string());
  line("array", array);
  line("ntasks", "1");
  line("cpus-per-task", std::to_string(o.threads));
  line("output", o.out_dir + "/cell-%4a/slurm-%A_%a.log");
  line("chdir", std::filesystem::current_path().string());
  if (!slurm.partition.empty()) line("partition", slurm.partition);
  if (!slurm.time.empty()) line("time", slurm.time);
  if (!slurm.mem.empty()) line("mem", slurm.mem);
  for (const auto& extra : slurm.extra) script += "#SBATCH " + extra + "\n";
  std::vector<std::string> quoted;
  for (const auto& a : CellArgv(o, "CELL"))
    quoted.push_back(a == "CELL" ? "\"$SLURM_ARRAY_TASK_ID\"" : ShellQuote(a));
  return script + "exec " + Join(quoted, " ") + "\n";
}

}  // namespace

std::string EmitSlurm(const SweepOptions& o, const SlurmOptions& slurm) {
  PrepareSweepFolder(o);
  const SweepStatus status = ReadSweepStatus(o);
  if (status.pending.empty())
    throw UsageError("every cell of " + o.out_dir + " is complete; nothing to submit (--collect)");
  std::vector<std::string> indices;
  for (size_t i : status.pending) {
    if (i % 256 == 0) CheckInterrupt();
    indices.push_back(std::to_string(i));
    EnsureDirectory(CellDir(o, i));  // Slurm opens the task's output file before it starts
  }
  std::string array = Join(indices, ",");
  if (slurm.max_parallel > 0) array += "%" + std::to_string(slurm.max_parallel);
  const std::string path = JoinPath(o.out_dir, "sweep.sbatch");
  WriteFileAtomically(path, ScriptText(o, slurm, array, path));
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
