#include "core/replay/replay.h"

#include <chrono>
#include <cmath>
#include <filesystem>

#include "core/data/city.h"
#include "core/replay/replay_data.h"
#include "core/replay/site_files.h"
#include "core/replay/trace_reader.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/log.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

// Files of the site that come from Leaflet, relative to its folder.
constexpr const char* kLeafletFiles[] = {"leaflet.js", "leaflet.css"};
constexpr const char* kLeafletImages = "images";

void RequireLeafletFile(const std::string& path, bool folder) {
  std::error_code ec;
  const bool present =
      folder ? std::filesystem::is_directory(path, ec) : std::filesystem::is_regular_file(path, ec);
  if (!present)
    throw UsageError("Leaflet: " + path + " is missing; install Debian's package libjs-leaflet " +
                     "(apt-get install libjs-leaflet) or give --leaflet DIR and " +
                     "--leaflet-licence FILE");
}

void CheckLeaflet(const ReplayOptions& o) {
  for (const char* file : kLeafletFiles) RequireLeafletFile(JoinPath(o.leaflet_dir, file), false);
  RequireLeafletFile(JoinPath(o.leaflet_dir, kLeafletImages), true);
  RequireLeafletFile(o.leaflet_licence, false);
}

void CopyLeaflet(const ReplayOptions& o, const RunFolder& folder) {
  const std::string to = folder.Path("leaflet");
  EnsureDirectory(JoinPath(to, kLeafletImages));
  for (const char* file : kLeafletFiles)
    WriteFileAtomically(JoinPath(to, file), ReadFile(JoinPath(o.leaflet_dir, file)));
  for (const auto& entry :
       std::filesystem::directory_iterator(JoinPath(o.leaflet_dir, kLeafletImages))) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    WriteFileAtomically(JoinPath(JoinPath(to, kLeafletImages), name),
                        ReadFile(entry.path().string()));
  }
  WriteFileAtomically(JoinPath(to, "LICENSE"), ReadFile(o.leaflet_licence));
}

// The depot and the box become the page's origin and map bounds, in integer micro-degrees
// (docs/replay.md §3): a meta.yaml point off the globe (say 1e308) would reach it overflowed.
void RequireOnGlobe(const std::string& meta_path, const std::string& key, double lng, double lat) {
  if (std::abs(lng) <= 180 && std::abs(lat) <= 90) return;
  throw UsageError(meta_path + ": " + key + ": (" + FormatDouble(lng) + ", " + FormatDouble(lat) +
                   ") is not a longitude in [-180, 180] and a latitude in [-90, 90]");
}

// The city box and the depot: the city folder's when given (docs/formats.md §3.3), else the
// traces' extent and where their UAVs stand at x_m = y_m = 0.
void PlaceScene(const ReplayOptions& o, ReplayScene* scene) {
  std::optional<LngLat> trace_depot;
  for (const auto& t : scene->traces)
    if (t.depot && !trace_depot) trace_depot = t.depot;
  if (!o.data_dir.empty()) {
    const CityMeta meta = LoadCity(o.data_dir).meta;
    const std::string meta_path = JoinPath(o.data_dir, "meta.yaml");
    RequireOnGlobe(meta_path, "depot", meta.depot.lng, meta.depot.lat);
    RequireOnGlobe(meta_path, "bbox", meta.bbox.lng_min, meta.bbox.lat_min);
    RequireOnGlobe(meta_path, "bbox", meta.bbox.lng_max, meta.bbox.lat_max);
    scene->city = meta.city;
    scene->synthetic = meta.synthetic;
    scene->box = meta.bbox;
    scene->box_source = "data";
    scene->depot = meta.depot;
    if (trace_depot && std::max(std::abs(trace_depot->lng - meta.depot.lng),
                                std::abs(trace_depot->lat - meta.depot.lat)) > 1e-5)
      throw UsageError("--data: the depot of " + o.data_dir + " (" + FormatDouble(meta.depot.lng) +
                       ", " + FormatDouble(meta.depot.lat) + ") is not the traces' (" +
                       FormatDouble(trace_depot->lng) + ", " + FormatDouble(trace_depot->lat) +
                       "): " + o.trace_dir + " was written on another city");
    return;
  }
  if (!trace_depot)
    throw UsageError("--trace: no UAV of " + o.trace_dir +
                     " is at the depot (x_m = y_m = 0) in any step; give --data CITY for it");
  scene->depot = *trace_depot;
  const ReplayTrace& first = scene->traces.front();
  scene->box = {first.lat_min, first.lat_max, first.lng_min, first.lng_max};
  for (const auto& t : scene->traces) {
    scene->box.lat_min = std::min(scene->box.lat_min, t.lat_min);
    scene->box.lat_max = std::max(scene->box.lat_max, t.lat_max);
    scene->box.lng_min = std::min(scene->box.lng_min, t.lng_min);
    scene->box.lng_max = std::max(scene->box.lng_max, t.lng_max);
  }
  scene->box_source = "trace";
}

std::string Title(const ReplayOptions& o, const ReplayScene& scene) {
  std::string where =
      scene.city.empty() ? std::filesystem::path(o.trace_dir).lexically_normal().filename().string()
                         : scene.city + (scene.synthetic.value_or(false) ? " (synthetic)" : "");
  return "tsrl replay: " + where;
}

}  // namespace

ReplayResult RunReplay(const ReplayOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  CheckLeaflet(o);
  ReplayScene scene;
  for (const auto& name : FindTraceFolders(o.trace_dir)) {
    log::Info("reading {}", JoinPath(o.trace_dir, name));
    scene.traces.push_back(ReadTrace(JoinPath(o.trace_dir, name), name));
  }
  PlaceScene(o, &scene);
  scene.title = Title(o, scene);
  scene.tiles = o.tiles == "none" ? "" : o.tiles;

  ReplayResult result;
  result.traces = static_cast<int>(scene.traces.size());
  result.days = static_cast<int>(ReplayDays(scene.traces).size());
  for (const auto& t : scene.traces)
    for (const auto& e : t.episodes) result.uav_steps += int64_t(e.lng_e6.size());

  RunFolder folder(o.out_dir, o.config, o.run, RunFolderOptions::Staged());
  const std::string data = ReplayDataJs(scene);
  result.data_bytes = static_cast<int64_t>(data.size());
  WriteFileAtomically(folder.Path("replay-data.js"), data);
  for (const SiteFile& file : ReplaySiteFiles())
    WriteFileAtomically(folder.Path(file.name), file.content);
  CopyLeaflet(o, folder);
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  folder.Complete({{"trace", o.trace_dir},
                   {"data", o.data_dir},
                   {"traces", std::to_string(result.traces)},
                   {"days", std::to_string(result.days)},
                   {"uav_steps", std::to_string(result.uav_steps)},
                   {"data_bytes", std::to_string(result.data_bytes)},
                   {"seconds", FormatFixed(result.seconds, 2)}});
  result.index_html = JoinPath(o.out_dir, "index.html");
  log::Debug("replay: {} traces, {} days, {} UAV steps, {} bytes of data in {:.2f} s",
             result.traces, result.days, result.uav_steps, result.data_bytes, result.seconds);
  return result;
}

}  // namespace tsrl
