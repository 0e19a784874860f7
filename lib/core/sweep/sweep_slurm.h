#pragma once
// A sweep as a Slurm array (docs/running.md §10.4): OUT/sweep.sbatch runs one array task per
// cell not yet complete, each `tsrl sweep --cell $SLURM_ARRAY_TASK_ID`.

#include <string>
#include <vector>

#include "core/sweep/sweep_folder.h"

namespace tsrl {

struct SlurmOptions {
  std::string partition, time, mem;
  int max_parallel = 0;            // the array's %M, 0 = no limit
  std::vector<std::string> extra;  // further #SBATCH lines, e.g. "--account=lab"
};

// Writes OUT/sweep.sbatch and returns its path.
std::string EmitSlurm(const SweepOptions& options, const SlurmOptions& slurm);
// `sbatch --parsable` on it (no shell); returns the job id.
std::string SubmitSlurm(const std::string& sbatch_path);

}  // namespace tsrl
