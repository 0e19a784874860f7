#pragma once
// sweep.csv from the finished cells (docs/formats.md §12.1).

#include <string>
#include <vector>

#include "core/sweep/sweep_folder.h"

namespace tsrl {

struct CollectResult {
  std::string csv_path;
  size_t rows = 0;
  std::vector<size_t> missing;  // cells without a complete evaluation
  std::string table;            // short text table for stdout
  // The cell that runs the spec's own config ("" when no cell does), and how many rows have no
  // Δ against it (the base cell is not complete, or lacks the row's method or episodes).
  std::string base_cell;
  size_t uncompared = 0;
  std::vector<std::string> problems;  // results.csv files that could not be read, and why
};

// Writes OUT/sweep.csv (atomically) from every complete cell, in cell order; the result lists
// the cells left out. Throws UsageError when the folder holds no sweep, or one of another spec
// or other inputs (its cells would be labelled with this spec's grid).
CollectResult CollectSweep(const SweepOptions& options);

}  // namespace tsrl
