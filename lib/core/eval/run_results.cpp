#include "core/eval/run_results.h"

#include <cmath>

#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

ResultsFile ReadRunResults(const std::string& path) {
  ResultsFile out;
  CsvReader csv(path);
  const auto c =
      ReadColumns(csv, {"city", "method", "uavs", "date", "seed", "profit"}, {"train_seed"});
  while (csv.Next()) {
    out.city = std::string(csv.field(c[0]));
    const int uavs = int(ParseInt(csv.field(c[2])).value_or(0));
    const std::string run = c[6] == kNoColumn ? "" : std::string(csv.field(c[6]));
    const auto profit = ParseDouble(csv.field(c[5]));
    if (!profit || !std::isfinite(*profit))
      throw UsageError(path + ":" + std::to_string(csv.line()) + ": profit '" +
                       std::string(csv.field(c[5])) + "' is not a number");
    out.methods[{std::string(csv.field(c[1])), uavs}][run]
               [{std::string(csv.field(c[3])), std::string(csv.field(c[4]))}] = *profit;
  }
  return out;
}

std::vector<Episode> SharedEpisodes(const RunResults& a, const RunResults& b) {
  std::vector<Episode> shared;
  if (a.empty()) return shared;
  for (const auto& [episode, profit] : a.begin()->second) {
    bool everywhere = true;
    for (const RunResults* side : {&a, &b})
      for (const auto& [seed, profits] : *side) everywhere &= profits.count(episode) > 0;
    if (everywhere) shared.push_back(episode);
  }
  return shared;
}

RunProfits OnEpisodes(const RunResults& runs, const std::vector<Episode>& episodes,
                      const std::string& label, const std::string& reference) {
  RunProfits out;
  for (const auto& [seed, profits] : runs) {
    out.emplace_back();
    for (const auto& e : episodes) {
      const auto match = profits.find(e);
      if (match == profits.end())
        throw RuntimeError(label + (seed.empty() ? "" : " (training seed " + seed + ")") +
                           " lacks the episode " + e.first + " seed " + e.second + " that " +
                           reference + " played");
      out.back().push_back(match->second);
    }
  }
  return out;
}

}  // namespace tsrl
