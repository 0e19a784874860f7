#pragma once
// Per-episode profits read back from an eval's results.csv, grouped by method, fleet size and
// training run, for comparisons between folders: an ablation's variants, a sweep's cells
// (docs/methods.md §16).

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/eval/over_runs.h"

namespace tsrl {

using Episode = std::pair<std::string, std::string>;  // (date, seed) as results.csv has them
using EpisodeProfits = std::map<Episode, double>;
// A method's training runs (train_seed, "" when it is not trained) -> the episodes' profits.
using RunResults = std::map<std::string, EpisodeProfits>;
// (method, uavs) -> its runs.
using MethodResults = std::map<std::pair<std::string, int>, RunResults>;

struct ResultsFile {
  std::string city;
  MethodResults methods;
};

// Reads results.csv (docs/formats.md §6.1); a file without train_seed (an older tsrl) is one run
// a method. Throws UsageError naming path:line for a profit that is not a finite number.
ResultsFile ReadRunResults(const std::string& path);

// The episodes every run of both sides played, in order.
std::vector<Episode> SharedEpisodes(const RunResults& a, const RunResults& b);

// Each run's profits on `episodes`, in their order. Throws RuntimeError naming `label`, the run
// and the first episode it lacks, which `reference` played.
RunProfits OnEpisodes(const RunResults& runs, const std::vector<Episode>& episodes,
                      const std::string& label, const std::string& reference);

}  // namespace tsrl
