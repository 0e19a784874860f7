#pragma once
// What `tsrl sweep` and `tsrl ablate` share: the execution flags (--jobs, --cell, --collect,
// --emit slurm, --submit and the Slurm resources) and running a loaded sweep by them.

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

#include "cli_common.h"
#include "core/sweep/sweep_slurm.h"

namespace tsrl::cli {

struct SweepDriveFlags {
  int jobs = 0;
  std::string cell;  // as given, checked against the sweep's cells (ParseCellIndex)
  // Whether --cell was given at all: `--cell ""` (an array task whose SLURM_ARRAY_TASK_ID is
  // empty) is a bad index, not "no --cell".
  const CLI::Option* cell_option = nullptr;
  bool cell_given() const { return cell_option && cell_option->count() > 0; }
  std::string train_seed;  // with --cell: that training run alone (RunTrainingRun)
  const CLI::Option* train_seed_option = nullptr;
  bool train_seed_given() const { return train_seed_option && train_seed_option->count() > 0; }
  bool collect = false, submit = false;
  std::string emit;
  SlurmOptions slurm;
};

void AddSweepDriveFlags(CLI::App* app, SweepDriveFlags* flags);

// Fills the parts of SweepOptions every sweep command shares (the executable, --out, --threads).
SweepOptions MakeSweepOptions(SweepSpec spec, const CommonOptions& common,
                              const std::string& command);

// Runs the sweep as the flags say. `tables` runs after every collection that found every cell
// complete (a local run's end or --collect), to write the command's own tables from its cells.
// --collect with cells missing writes sweep.csv from the others and throws RuntimeError
// naming the missing ones (exit 1).
void DriveSweep(const SweepDriveFlags& flags, const SweepOptions& options,
                const std::function<void()>& tables = {});

}  // namespace tsrl::cli
