#pragma once
// The data file of a replay site, replay-data.js (docs/replay.md §3): one script assigning
// window.TSRL_REPLAY, since a page opened from disk may not fetch JSON. Everything the page
// needs per frame is precomputed here, so the page only indexes arrays.

#include <optional>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/replay/trace_reader.h"

namespace tsrl {

struct ReplayScene {
  std::string title;
  std::string city;  // "" when no city folder was given
  std::optional<bool> synthetic;
  Bbox box;
  std::string box_source;  // "data" (the city folder's meta.yaml) or "trace" (its extent)
  LngLat depot;
  std::string tiles;  // tile URL template; "" draws the grid only
  std::vector<ReplayTrace> traces;
};

// The (date, seed) episodes of all traces, sorted: the page's day picker.
std::vector<std::pair<std::string, uint64_t>> ReplayDays(const std::vector<ReplayTrace>& traces);

std::string ReplayDataJs(const ReplayScene& scene);

}  // namespace tsrl
