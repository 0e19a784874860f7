#pragma once
// Running a sweep (docs/running.md §10): every cell as its own `tsrl sweep --cell I` process,
// locally with a pool of workers or as one Slurm array task per cell, then sweep.csv from the
// finished cells.
//
//   OUT/spec.yaml, inputs.yaml   what the sweep runs (a rerun with another spec is refused)
//   OUT/shared/<stage>[-<hash>]  a stage whose outputs several cells share (Stage I, the tuned
//                                speeds, a synthetic city), made once under a lock
//   OUT/cell-0007/               one cell: point.yaml, config.yaml, manifest.yaml, log.txt,
//                                cell.log (its stages' output), train-high/, eval/
//   OUT/sweep.csv                one row per cell x method x fleet size

#include <string>
#include <vector>

#include "core/config/run_folder.h"
#include "core/sweep/sweep_spec.h"

namespace tsrl {

struct SweepOptions {
  SweepSpec spec;
  std::string out_dir;  // absolute
  std::string tsrl;     // the executable the cells and stages run
  int threads = 1;      // per cell
  RunInfo run;
};

struct SweepStatus {
  size_t cells = 0, complete = 0;
  std::vector<size_t> pending;  // not complete (never run, failed or interrupted)
};
SweepStatus ReadSweepStatus(const SweepOptions& options);

struct SweepRunResult {
  size_t ran = 0, skipped = 0;
  std::vector<size_t> failed;
  double seconds = 0;
};

// Runs every cell that is not complete with `jobs` worker processes, a line per finished cell
// on stderr. A failing cell does not stop the others; the result lists it.
SweepRunResult RunSweepLocally(const SweepOptions& options, int jobs);

// Runs cell `index` in this process's folder OUT/cell-NNNN, its stages as child processes;
// stages that already completed are skipped and training stages resume their checkpoint.
void RunCell(const SweepOptions& options, size_t index);

struct CollectResult {
  std::string csv_path;
  size_t rows = 0;
  std::vector<size_t> missing;  // cells without a complete evaluation
  std::string table;            // short text table for stdout
};
// Writes OUT/sweep.csv from every complete cell (docs/formats.md §12).
CollectResult CollectSweep(const SweepOptions& options);

struct SlurmOptions {
  std::string partition, time, mem;
  int max_parallel = 0;            // the array's %M, 0 = no limit
  std::vector<std::string> extra;  // further #SBATCH lines, e.g. "--account=lab"
};
// Writes OUT/sweep.sbatch, one array task per cell not yet complete, each running
// `tsrl sweep --cell $SLURM_ARRAY_TASK_ID` with absolute paths; returns its path.
std::string EmitSlurm(const SweepOptions& options, const SlurmOptions& slurm);
// sbatch --parsable on it; returns the job id.
std::string SubmitSlurm(const std::string& sbatch_path);

}  // namespace tsrl
