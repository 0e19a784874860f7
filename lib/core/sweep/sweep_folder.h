#pragma once
// What a sweep folder holds and which sweep it belongs to (docs/running.md §10.2):
//
//   OUT/spec.yaml, inputs.yaml   what the sweep runs: a copy of the spec and the resolved
//                                --data, --low, --threads, --config and --set. Written by the
//                                first command on the folder and compared by every later one
//                                (run, cell, Slurm, collect), so a folder never mixes two
//                                experiments and its cells are never labelled with another's
//                                grid.
//   OUT/shared/<stage>[-<hash>]  a stage several cells share (core/sweep/sweep_cell.h)
//   OUT/cell-0007/               one cell's run folder
//   OUT/sweep.csv                the collected table (core/sweep/sweep_collect.h)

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

std::string CellDir(const SweepOptions& options, size_t index);

// Creates the folder and records the sweep in it; throws UsageError when it holds another
// sweep (another spec, or other --data, --low, --threads, --config or --set).
void PrepareSweepFolder(const SweepOptions& options);
// For --collect: throws UsageError when the folder was never run, or was run with another
// spec or other inputs (the thread count aside, which does not change what a cell is).
void CheckSweepFolder(const SweepOptions& options);

struct SweepStatus {
  size_t cells = 0, complete = 0;
  std::vector<size_t> pending;  // not complete (never run, failed or interrupted)
};
SweepStatus ReadSweepStatus(const SweepOptions& options);

// "cell-0001, cell-0004, ..." for messages, the first `most` names and a count of the rest.
std::string CellList(const std::vector<size_t>& cells, size_t most = 20);

}  // namespace tsrl
