#pragma once
// `tsrl replay`: a static web page replaying the traces of `eval --trace` (docs/replay.md). The
// site opens from disk (file://, no server): index.html, the page's script and style, its data
// in replay-data.js, and a copy of Leaflet with its licence.

#include <cstdint>
#include <string>

#include "core/config/config.h"
#include "core/config/run_folder.h"

namespace tsrl {

inline constexpr const char* kOpenStreetMapTiles = "https://tile.openstreetmap.org/{z}/{x}/{y}.png";

struct ReplayOptions {
  std::string trace_dir;  // written by eval --trace
  std::string data_dir;   // optional city folder: the city box and the depot
  std::string out_dir;
  std::string tiles = kOpenStreetMapTiles;  // "" or "none": the lng/lat grid only
  // Debian's libjs-leaflet (docs/replay.md §1).
  std::string leaflet_dir = "/usr/share/javascript/leaflet";
  std::string leaflet_licence = "/usr/share/doc/libjs-leaflet/copyright";
  Config config;  // recorded in the site's config.yaml
  RunInfo run;
};

struct ReplayResult {
  int traces = 0;  // method x fleet size folders
  int days = 0;    // (date, seed) episodes
  int64_t uav_steps = 0;
  int64_t data_bytes = 0;  // size of replay-data.js
  std::string index_html;
  double seconds = 0;
};

// Reads every trace folder of `trace_dir`, then writes the site into `out_dir` as a staged run
// folder (docs/running.md §1). Throws UsageError for missing Leaflet files, a missing or empty
// trace folder, or a CSV it cannot read (naming the file, line and column).
ReplayResult RunReplay(const ReplayOptions& options);

}  // namespace tsrl
