#pragma once
// A sweep run on this machine (docs/running.md §10.4): each cell that is not complete as its
// own `tsrl sweep --cell I` process, `jobs` at a time.

#include <vector>

#include "core/sweep/sweep_folder.h"

namespace tsrl {

struct SweepRunResult {
  size_t ran = 0, skipped = 0;
  std::vector<size_t> failed;
  double seconds = 0;
};

// Runs every cell that is not complete, a line per finished cell on stderr. A failing cell does
// not stop the others; the result lists it. One such process drives a folder at a time. A
// SIGINT, SIGTERM or SIGHUP is forwarded to the running cells, which mark themselves interrupted;
// then Interrupted is thrown, with the command that resumes the sweep as advice.
SweepRunResult RunSweepLocally(const SweepOptions& options, int jobs);

}  // namespace tsrl
