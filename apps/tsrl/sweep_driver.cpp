#include "sweep_driver.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "core/sweep/sweep_cell.h"
#include "core/sweep/sweep_collect.h"
#include "core/sweep/sweep_local.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/log.h"
#include "core/util/strings.h"
#include "core/util/subprocess.h"

namespace tsrl::cli {

namespace {

int DefaultJobs(int threads) {
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, cores / std::max(1, threads));
}

// Writes sweep.csv and prints its table; returns the cells left out.
std::vector<size_t> Collect(const SweepOptions& o, const std::function<void()>& tables) {
  CollectResult r = CollectSweep(o);
  std::printf("%s", r.table.c_str());
  std::printf("%zu rows from %zu of %zu cells -> %s\n", r.rows,
              o.spec.points.size() - r.missing.size(), o.spec.points.size(), r.csv_path.c_str());
  if (!r.missing.empty())
    log::Warn("{} cell(s) not complete, left out of sweep.csv: {}", r.missing.size(),
              CellList(r.missing));
  for (const std::string& problem : r.problems) log::Warn("{}", problem);
  if (r.uncompared > 0)
    log::Warn(
        "{} row(s) of sweep.csv have no Δ against the base cell {}: a results.csv could not be "
        "read, or the base cell is not complete or lacks their method, fleet size or episodes",
        r.uncompared, r.base_cell);
  if (tables && r.missing.empty()) tables();
  return r.missing;
}

void CollectOnly(const SweepOptions& o, const std::function<void()>& tables) {
  const std::vector<size_t> missing = Collect(o, tables);
  if (!missing.empty())
    throw RuntimeError(std::to_string(missing.size()) + " of " +
                       std::to_string(o.spec.points.size()) +
                       " cell(s) are not complete, so sweep.csv lacks them: " + CellList(missing) +
                       "; run them (the same command without --collect), then collect again");
}

void RunLocally(const SweepDriveFlags& flags, const SweepOptions& o,
                const std::function<void()>& tables) {
  const int jobs = flags.jobs > 0 ? flags.jobs : DefaultJobs(o.threads);
  SweepRunResult r = RunSweepLocally(o, jobs);
  log::Info("{} cell(s) run, {} already complete, {} failed, in {:.0f} s", r.ran, r.skipped,
            r.failed.size(), r.seconds);
  Collect(o, tables);
  if (!r.failed.empty())
    throw RuntimeError(std::to_string(r.failed.size()) + " cell(s) failed: " + CellList(r.failed) +
                       " (each cell's cell.log says why; rerun to retry them)");
}

void Emit(const SweepDriveFlags& flags, const SweepOptions& o) {
  if (flags.emit != "slurm")
    throw UsageError("--emit: only 'slurm' is supported, not '" + flags.emit + "'");
  const SlurmScripts scripts = EmitSlurm(o, flags.slurm);
  if (!scripts.training.empty()) std::printf("wrote %s\n", scripts.training.c_str());
  std::printf("wrote %s\n", scripts.cells.c_str());
  std::vector<std::string> collect = SweepArgv(o);
  collect.push_back("--collect");
  if (!flags.submit) {
    if (scripts.training.empty())
      std::printf("submit with: sbatch %s\n", ShellQuote(scripts.cells).c_str());
    else
      std::printf(
          "submit with: job=$(sbatch --parsable %s) && sbatch --dependency=afterok:${job%%%%;*} "
          "--kill-on-invalid-dep=yes %s\n",
          ShellQuote(scripts.training).c_str(), ShellQuote(scripts.cells).c_str());
    return;
  }
  std::string training_job;
  if (!scripts.training.empty()) training_job = SubmitSlurm(scripts.training);
  const std::string job = SubmitSlurm(scripts.cells, training_job);
  if (!training_job.empty()) std::printf("submitted training job %s; ", training_job.c_str());
  std::printf("submitted job %s; when it is done, collect with: %s\n", job.c_str(),
              CommandLine(collect).c_str());
}

}  // namespace

void AddSweepDriveFlags(CLI::App* app, SweepDriveFlags* f) {
  app->add_option("--jobs", f->jobs, "cells run at once (default: cores / --threads)")
      ->check(CLI::Range(1, 1024));
  f->cell_option = app->add_option("--cell", f->cell,
                                   "run only this cell, 0 to cells - 1 (what an array task calls)");
  f->train_seed_option = app->add_option(
      "--train-seed", f->train_seed,
      "with --cell: only the cell's training run of this seed (one of the spec's train_seeds); "
      "the cell's other runs may train beside it, and --cell alone then evaluates them");
  app->add_flag("--collect", f->collect, "(re)build the tables from the finished cells");
  app->add_option("--emit", f->emit, "write a job script instead of running: slurm");
  app->add_flag("--submit", f->submit, "with --emit slurm: submit it with sbatch");
  app->add_option("--partition", f->slurm.partition, "Slurm partition");
  app->add_option("--time", f->slurm.time, "Slurm time limit per cell, e.g. 02:00:00");
  app->add_option("--mem", f->slurm.mem, "Slurm memory per cell, e.g. 4G");
  app->add_option("--max-parallel", f->slurm.max_parallel, "Slurm: array tasks at once (%M)")
      ->check(CLI::Range(1, 100000));
  app->add_option("--sbatch-arg", f->slurm.extra,
                  "a further sbatch option as --name=value, e.g. --account=lab; repeatable");
}

SweepOptions MakeSweepOptions(SweepSpec spec, const CommonOptions& common,
                              const std::string& command) {
  SweepOptions o;
  o.spec = std::move(spec);
  o.out_dir = AbsolutePath(common.out);
  o.tsrl = SelfExecutable();
  o.threads = common.threads;
  o.run = MakeRunInfo(command, common);
  return o;
}

void DriveSweep(const SweepDriveFlags& flags, const SweepOptions& o,
                const std::function<void()>& tables) {
  if (int(flags.cell_given()) + int(flags.collect) + int(!flags.emit.empty()) > 1)
    throw UsageError("give at most one of --cell, --collect and --emit");
  if (flags.submit && flags.emit.empty()) throw UsageError("--submit needs --emit slurm");
  if (flags.train_seed_given() && !flags.cell_given())
    throw UsageError("--train-seed goes with --cell: it trains one run of that cell");
  if (flags.train_seed_given())
    RunTrainingRun(o, ParseCellIndex(flags.cell, o.spec.points.size()),
                   ParseTrainSeed(flags.train_seed, o.spec));
  else if (flags.cell_given())
    RunCell(o, ParseCellIndex(flags.cell, o.spec.points.size()));
  else if (flags.collect)
    CollectOnly(o, tables);
  else if (!flags.emit.empty())
    Emit(flags, o);
  else
    RunLocally(flags, o, tables);
}

}  // namespace tsrl::cli
