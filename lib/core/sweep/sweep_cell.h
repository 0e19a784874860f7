#pragma once
// One sweep cell (docs/running.md §10.2, §10.3): OUT/cell-NNNN is its run folder (point.yaml,
// config.yaml, manifest.yaml, log.txt, cell.log with its stages' output); its stages run as
// child processes in order. A stage several cells share (the city, tune-speed, train-low, over
// the keys it reads) lives in OUT/shared/<stage>[-<hash>] and is made once: the first cell to
// need it makes it under a lock, the others wait for the lock and reuse it.

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/sweep/sweep_folder.h"

namespace tsrl {

// `tsrl sweep --spec S --out O` with every input the folder records (--threads, --data, --low,
// --config, --set, --max-cells), absolute where they are paths: what a later command on the
// folder must repeat.
std::vector<std::string> SweepArgv(const SweepOptions& options);
// SweepArgv plus `--cell INDEX`: what the local pool runs and the resume advice names.
std::vector<std::string> CellArgv(const SweepOptions& options, const std::string& index);

// The folder of cell `index`'s training run for `seed`, one of the spec's train_seeds.
std::string TrainingRunDir(const SweepOptions& options, size_t index, uint64_t seed);

// `--cell TEXT` of a sweep with `cells` cells; UsageError naming the valid range otherwise.
size_t ParseCellIndex(const std::string& text, size_t cells);
// `--train-seed TEXT`: one of the spec's train_seeds; UsageError naming them otherwise.
uint64_t ParseTrainSeed(const std::string& text, const SweepSpec& spec);

// Runs cell `index` (< the number of cells) in this process: stages that completed are skipped,
// training stages continue their checkpoint. After an interrupt, the advice names the interrupted
// stage's folder and the command that resumes the cell.
void RunCell(const SweepOptions& options, size_t index);

// Runs one training run of cell `index`: the shared stages before train-high (made once, under
// their locks) and train-high for `seed` alone, its output in cell-NNNN/train-seed-<seed>.log.
// The cell's other runs may train at the same time in other processes; the cell itself is not
// complete until RunCell evaluates them all (docs/running.md §14). A finished run is not
// started again.
void RunTrainingRun(const SweepOptions& options, size_t index, uint64_t seed);

// The time since `start` as cells and the pool report it: "12m05s", "2h03m".
std::string TimeSince(std::chrono::steady_clock::time_point start);

}  // namespace tsrl
