#pragma once
// A sweep as a Slurm array (docs/running.md §10.4): OUT/sweep.sbatch runs one array task per
// cell not yet complete, each `tsrl sweep --cell $SLURM_ARRAY_TASK_ID`. With train_seeds,
// OUT/sweep-train.sbatch first runs one array task per training run not yet complete
// (`--cell C --train-seed S`), so that a cell's runs train side by side.

#include <string>
#include <vector>

#include "core/sweep/sweep_folder.h"

namespace tsrl {

struct SlurmOptions {
  std::string partition, time, mem;
  int max_parallel = 0;            // the array's %M, 0 = no limit
  std::vector<std::string> extra;  // further sbatch options, each --name or --name=value
};

struct SlurmScripts {
  std::string cells;
  std::string training;  // empty: no training run to make first
};

// Writes OUT/sweep.sbatch, and OUT/sweep-train.sbatch when a pending cell has a training run
// to make (else removes a stale one), and returns their paths. Every value from the command
// line is quoted for the reader of its line: sbatch for the #SBATCH lines, the shell for the
// command; a line break in a value, which would end its line early, is refused with UsageError
// naming the option.
SlurmScripts EmitSlurm(const SweepOptions& options, const SlurmOptions& slurm);
// `sbatch --parsable` on it (no shell), after job `after` succeeds if one is given; returns the
// job id.
std::string SubmitSlurm(const std::string& sbatch_path, const std::string& after = "");

}  // namespace tsrl
