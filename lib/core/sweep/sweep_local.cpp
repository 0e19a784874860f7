#include "core/sweep/sweep_local.h"

#include <chrono>
#include <map>

#include "core/sweep/sweep_cell.h"
#include "core/util/atomic_file.h"
#include "core/util/folder_lock.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/subprocess.h"

namespace tsrl {

namespace {

using Clock = std::chrono::steady_clock;

struct RunningCell {
  size_t cell;
  Clock::time_point started;
};

}  // namespace

SweepRunResult RunSweepLocally(const SweepOptions& o, int jobs) {
  const auto start = Clock::now();
  FolderLock lock(o.out_dir, "sweep");  // one sweep process per folder; cells lock their own
  PrepareSweepFolder(o);
  const SweepStatus status = ReadSweepStatus(o);
  SweepRunResult result;
  result.skipped = status.complete;
  log::Info("{} cells: {} complete, {} to run, {} at a time ({} thread(s) each)", status.cells,
            status.complete, status.pending.size(), jobs, o.threads);
  ChildProcesses children;
  std::map<pid_t, RunningCell> running;
  size_t next = 0, finished = 0;
  try {
    while (next < status.pending.size() || !running.empty()) {
      while (int(running.size()) < jobs && next < status.pending.size()) {
        const size_t cell = status.pending[next++];
        EnsureDirectory(CellDir(o, cell));
        const pid_t pid = children.Start(CellArgv(o, std::to_string(cell)),
                                         {JoinPath(CellDir(o, cell), "cell.log"), false, {}});
        running[pid] = {cell, Clock::now()};
      }
      const ChildExit exit = children.WaitAny();
      const RunningCell done = running.at(exit.pid);
      running.erase(exit.pid);
      ++finished;
      const std::string took = TimeSince(done.started);
      if (exit.code == 0) {
        ++result.ran;
        log::Info("{} done in {} ({}/{}): {}", CellName(done.cell), took, finished,
                  status.pending.size(), PointText(o.spec.points[done.cell]));
      } else {
        result.failed.push_back(done.cell);
        log::Warn("{} failed (exit {}) after {} ({}/{}); see {}", CellName(done.cell), exit.code,
                  took, finished, status.pending.size(),
                  JoinPath(CellDir(o, done.cell), "cell.log"));
      }
    }
  } catch (const Interrupted&) {
    SetInterruptAdvice(
        "the running cells are marked interrupted; resume with the same command (complete cells "
        "are skipped, training stages continue from their checkpoints): " +
        CommandLine(o.run.argv));
    throw;
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

}  // namespace tsrl
