#include "core/replay/trace_reader.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <regex>
#include <unordered_map>

#include "core/eval/trace.h"
#include "core/sim/types.h"
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/sha256.h"
#include "core/util/strings.h"

namespace tsrl {

const char* ReplayTaskStateName(ReplayTaskState state) {
  switch (state) {
    case ReplayTaskState::kOpen:
      return "open";
    case ReplayTaskState::kAssigned:
      return "assigned";
    case ReplayTaskState::kDone:
      return "done";
    case ReplayTaskState::kExpired:
      return "expired";
  }
  return "?";
}

namespace {

using EpisodeKey = std::pair<std::string, uint64_t>;  // date, seed

struct StepRow {
  double t_min;
  int uav;
  uint8_t status;
  int64_t lng_e6, lat_e6;
  double airspeed_mpm, groundspeed_mpm, wind_u_ms, wind_v_ms, battery_kj;
};

struct EventRow {
  int64_t line;
  double t_min;
  int uav;
  std::string event, order_id;
  int task;  // -1 when the row names none
  int64_t lng_e6, lat_e6;
  int step = 0;
};

[[noreturn]] void BadField(const CsvReader& csv, const std::string& column,
                           const std::string& what) {
  throw UsageError(csv.path() + ":" + std::to_string(csv.line()) + ": column " + column + ": " +
                   what);
}

// The range a column's numbers must lie in. The page gets positions as integer micro-degrees and
// several columns as integers in a finer unit (docs/replay.md §3), which JavaScript holds exactly
// only up to 2^53; a number beyond that (1e308 in a lat column) would reach it overflowed.
struct Range {
  double min, max;
};
constexpr double kExactInJs = 9007199254740992.0;  // 2^53
constexpr Range kAnyNumber = {-std::numeric_limits<double>::max(),
                              std::numeric_limits<double>::max()};
constexpr Range kLongitude = {-180, 180}, kLatitude = {-90, 90};
constexpr Range ScaledRange(double scale) { return {-kExactInJs / scale, kExactInJs / scale}; }

// ParseDouble already refuses nan, inf and numbers beyond the range of a double.
double Number(const CsvReader& csv, size_t index, const std::string& column,
              Range range = kAnyNumber) {
  auto v = ParseDouble(csv.field(index));
  if (!v) BadField(csv, column, "expected a number, got '" + std::string(csv.field(index)) + "'");
  if (*v < range.min || *v > range.max)
    BadField(csv, column,
             "expected a number in [" + FormatDouble(range.min) + ", " + FormatDouble(range.max) +
                 "], got '" + std::string(Trim(csv.field(index))) + "'");
  return *v;
}

// A UAV or task index: an integer >= `min` that fits an int, with room for the count one past it.
int64_t Integer(const CsvReader& csv, size_t index, const std::string& column, int64_t min,
                int64_t max = std::numeric_limits<int>::max() - 1) {
  auto v = ParseInt(csv.field(index));
  if (!v || *v < min || *v > max)
    BadField(csv, column,
             "expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) +
                 "], got '" + std::string(csv.field(index)) + "'");
  return *v;
}

// Seeds are any uint64 (eval --seeds).
uint64_t Seed(const CsvReader& csv, size_t index) {
  const std::string_view text = Trim(csv.field(index));
  uint64_t v = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size())
    BadField(csv, "seed", "expected an integer in [0, 2^64), got '" + std::string(text) + "'");
  return v;
}

int64_t MicroDegrees(double degrees) { return std::llround(degrees * 1e6); }

uint8_t StatusCode(const CsvReader& csv, size_t index) {
  for (int s = 0; s < kNumUavStatuses; ++s)
    if (csv.field(index) == UavStatusName(static_cast<UavStatus>(s)))
      return static_cast<uint8_t>(s);
  std::vector<std::string> names;
  for (int s = 0; s < kNumUavStatuses; ++s)
    names.push_back(UavStatusName(static_cast<UavStatus>(s)));
  BadField(csv, "status",
           "unknown status '" + std::string(csv.field(index)) +
               "' (docs/model.md §3: " + Join(names, ", ") + ")");
}

void Extend(ReplayTrace* trace, bool* any, double lng, double lat) {
  if (!*any) {
    trace->lng_min = trace->lng_max = lng;
    trace->lat_min = trace->lat_max = lat;
    *any = true;
  }
  trace->lng_min = std::min(trace->lng_min, lng);
  trace->lng_max = std::max(trace->lng_max, lng);
  trace->lat_min = std::min(trace->lat_min, lat);
  trace->lat_max = std::max(trace->lat_max, lat);
}

std::map<EpisodeKey, std::vector<StepRow>> ReadSteps(const std::string& path, ReplayTrace* trace,
                                                     bool* any_position) {
  CsvReader csv(path);
  const auto c = RequireColumns(
      csv, {"date", "seed", "t_min", "uav", "status", "x_m", "y_m", "lng", "lat", "airspeed_mpm",
            "groundspeed_mpm", "wind_u_ms", "wind_v_ms", "battery_kj"});
  std::map<EpisodeKey, std::vector<StepRow>> rows;
  while (csv.Next()) {
    if (csv.malformed() || csv.size() <= *std::max_element(c.begin(), c.end()))
      throw UsageError(path + ":" + std::to_string(csv.line()) + ": malformed row");
    EpisodeKey key{std::string(csv.field(c[0])), Seed(csv, c[1])};
    const double x = Number(csv, c[5], "x_m"), y = Number(csv, c[6], "y_m");
    const double lng = Number(csv, c[7], "lng", kLongitude);
    const double lat = Number(csv, c[8], "lat", kLatitude);
    StepRow row{Number(csv, c[2], "t_min"),
                int(Integer(csv, c[3], "uav", 0)),
                StatusCode(csv, c[4]),
                MicroDegrees(lng),
                MicroDegrees(lat),
                Number(csv, c[9], "airspeed_mpm", ScaledRange(kSpeedScale)),
                Number(csv, c[10], "groundspeed_mpm", ScaledRange(kSpeedScale)),
                Number(csv, c[11], "wind_u_ms", ScaledRange(kWindScale)),
                Number(csv, c[12], "wind_v_ms", ScaledRange(kWindScale)),
                Number(csv, c[13], "battery_kj", ScaledRange(kBatteryScale))};
    if (!trace->depot && x == 0 && y == 0) trace->depot = LngLat{lng, lat};
    Extend(trace, any_position, lng, lat);
    rows[key].push_back(row);
  }
  return rows;
}

// Lays the rows of one episode out step-major; every UAV needs exactly one row per step.
ReplayEpisode BuildEpisode(const std::string& path, const EpisodeKey& key,
                           std::vector<StepRow> rows) {
  std::stable_sort(rows.begin(), rows.end(), [](const StepRow& a, const StepRow& b) {
    return a.t_min != b.t_min ? a.t_min < b.t_min : a.uav < b.uav;
  });
  ReplayEpisode e;
  e.date = key.first;
  e.seed = key.second;
  for (const auto& r : rows) {
    e.num_uavs = std::max(e.num_uavs, r.uav + 1);
    if (e.t_min.empty() || e.t_min.back() != r.t_min) e.t_min.push_back(r.t_min);
  }
  const size_t n = size_t(e.num_uavs);
  for (size_t k = 0; k < rows.size(); ++k) {
    const StepRow& r = rows[k];
    if (k >= e.t_min.size() * n || r.t_min != e.t_min[k / n] || size_t(r.uav) != k % n)
      throw UsageError(path + ": episode " + key.first + " seed " + std::to_string(key.second) +
                       " does not have exactly one row per UAV (0-" + std::to_string(n - 1) +
                       ") per step: UAV " + std::to_string(k % n) + " at t_min " +
                       FormatDouble(e.t_min[std::min(k / n, e.t_min.size() - 1)]) +
                       " is missing or repeated");
    if (r.uav == 0) {
      e.wind_ms.push_back(r.wind_u_ms);
      e.wind_ms.push_back(r.wind_v_ms);
    }
    e.lng_e6.push_back(r.lng_e6);
    e.lat_e6.push_back(r.lat_e6);
    e.status.push_back(r.status);
    e.battery_kj.push_back(r.battery_kj);
    e.airspeed_mpm.push_back(r.airspeed_mpm);
    e.groundspeed_mpm.push_back(r.groundspeed_mpm);
  }
  if (rows.size() != e.t_min.size() * n)
    throw UsageError(path + ": episode " + key.first + " seed " + std::to_string(key.second) +
                     " lacks rows of its last step");
  return e;
}

std::map<EpisodeKey, std::vector<EventRow>> ReadEvents(const std::string& path, ReplayTrace* trace,
                                                       bool* any_position) {
  CsvReader csv(path);
  const auto c = RequireColumns(
      csv, {"date", "seed", "t_min", "uav", "event", "order_id", "task_id", "lng", "lat"});
  std::map<EpisodeKey, std::vector<EventRow>> rows;
  while (csv.Next()) {
    if (csv.malformed() || csv.size() <= *std::max_element(c.begin(), c.end()))
      throw UsageError(path + ":" + std::to_string(csv.line()) + ": malformed row");
    EpisodeKey key{std::string(csv.field(c[0])), Seed(csv, c[1])};
    const double lng = Number(csv, c[7], "lng", kLongitude);
    const double lat = Number(csv, c[8], "lat", kLatitude);
    EventRow row{csv.line(),
                 Number(csv, c[2], "t_min"),
                 int(Integer(csv, c[3], "uav", -1)),
                 std::string(Trim(csv.field(c[4]))),
                 std::string(Trim(csv.field(c[5]))),
                 Trim(csv.field(c[6])).empty() ? -1 : int(Integer(csv, c[6], "task_id", 0)),
                 MicroDegrees(lng),
                 MicroDegrees(lat)};
    Extend(trace, any_position, lng, lat);
    rows[key].push_back(std::move(row));
  }
  return rows;
}

// Replays one episode's events against its step ends (docs/replay.md §3): an event belongs to the
// first step that ends at or after it, so the page's state at step s is what the events up to that
// step's end made it. A dispatch decision is the exception: made at time t at the start of the
// step that begins at t (docs/model.md §1.4), after the previous step's end was recorded, it
// belongs to the first step ending after t, where the UAV's status shows it too.
class EpisodeEvents {
 public:
  EpisodeEvents(const std::string& path, ReplayEpisode* episode)
      : path_(path), e_(*episode), carrying_(size_t(episode->num_uavs), -1) {}

  void Apply(std::vector<EventRow> events) {
    for (auto& ev : events) {
      auto it = ev.event == "sensing_assigned"
                    ? std::upper_bound(e_.t_min.begin(), e_.t_min.end(), ev.t_min)
                    : std::lower_bound(e_.t_min.begin(), e_.t_min.end(), ev.t_min);
      ev.step = it == e_.t_min.end() ? e_.num_steps() - 1 : int(it - e_.t_min.begin());
      CheckUav(ev);
    }
    std::stable_sort(events.begin(), events.end(),
                     [](const EventRow& a, const EventRow& b) { return a.step < b.step; });
    e_.carried.resize(e_.lng_e6.size());
    size_t next = 0;
    for (int s = 0; s < e_.num_steps(); ++s) {
      for (; next < events.size() && events[next].step == s; ++next) ApplyOne(events[next]);
      std::copy(carrying_.begin(), carrying_.end(), e_.carried.begin() + size_t(s) * e_.num_uavs);
    }
    for (auto& [id, task] : tasks_) e_.tasks.push_back(std::move(task));
  }

 private:
  void CheckUav(const EventRow& ev) const {
    if (ev.uav >= e_.num_uavs)
      throw UsageError(path_ + ":" + std::to_string(ev.line) + ": column uav: UAV " +
                       std::to_string(ev.uav) + ", but steps.csv has UAVs 0-" +
                       std::to_string(e_.num_uavs - 1) + " on " + e_.date + " seed " +
                       std::to_string(e_.seed));
  }

  void ApplyOne(const EventRow& ev) {
    const std::string& name = ev.event;
    if (name == "order_assigned" && ev.uav >= 0) carrying_[ev.uav] = OrderIndex(ev);
    if ((name == "order_delivered" || name == "order_returned") && ev.uav >= 0)
      carrying_[ev.uav] = -1;
    if (name == "order_delivered")
      e_.deliveries.push_back({ev.step, ev.lng_e6, ev.lat_e6, ev.uav, OrderIndex(ev)});
    if (name == "sensing_open" || name == "sensing_dropped")
      SetTask(ev, ReplayTaskState::kOpen, -1);
    if (name == "sensing_assigned") SetTask(ev, ReplayTaskState::kAssigned, ev.uav);
    if (name == "sensing_done") SetTask(ev, ReplayTaskState::kDone, ev.uav);
    if (name == "sensing_expired") SetTask(ev, ReplayTaskState::kExpired, ev.uav);
  }

  int OrderIndex(const EventRow& ev) {
    if (ev.order_id.empty())
      throw UsageError(path_ + ":" + std::to_string(ev.line) + ": column order_id: " + ev.event +
                       " without an order id");
    auto [it, added] = order_index_.try_emplace(ev.order_id, int(e_.orders.size()));
    if (added) e_.orders.push_back(ev.order_id);
    return it->second;
  }

  void SetTask(const EventRow& ev, ReplayTaskState state, int uav) {
    if (ev.task < 0)
      throw UsageError(path_ + ":" + std::to_string(ev.line) + ": column task_id: " + ev.event +
                       " without a task id");
    auto [it, added] = tasks_.try_emplace(ev.task);
    ReplayTask& task = it->second;
    if (added) task = {ev.task, ev.lng_e6, ev.lat_e6, {}};
    if (!task.changes.empty() && task.changes.back().step == ev.step) task.changes.pop_back();
    task.changes.push_back({ev.step, state, uav});
  }

  const std::string& path_;
  ReplayEpisode& e_;
  std::vector<int> carrying_;
  std::unordered_map<std::string, int> order_index_;
  std::map<int, ReplayTask> tasks_;
};

// A file's SHA-256 and its number of complete (newline-ended) lines, in one pass.
struct FileDigest {
  std::string sha256;
  int64_t lines = 0;
};

FileDigest DigestFile(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (!file) throw UsageError(path + ": cannot be read");
  Sha256 hash;
  FileDigest digest;
  std::vector<char> buffer(1 << 20);
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), file)) > 0) {
    hash.Update(buffer.data(), n);
    digest.lines += std::count(buffer.begin(), buffer.begin() + n, '\n');
  }
  const bool failed = std::ferror(file);
  std::fclose(file);
  if (failed) throw UsageError(path + ": cannot be read");
  digest.sha256 = hash.HexDigest();
  return digest;
}

// eval --trace writes trace.yaml after the two files: a file that is shorter than it says was cut
// short (a truncated copy, a full disk), one that differs otherwise was edited or rewritten by an
// eval that did not finish. Either would replay a day that did not happen as recorded.
void CheckAgainstManifest(const std::string& path, int64_t rows, const std::string& sha256) {
  const FileDigest digest = DigestFile(path);
  if (digest.sha256 == sha256) return;
  const int64_t found = std::max<int64_t>(0, digest.lines - 1);
  const std::string manifest = kTraceManifestFile;
  if (found < rows)
    throw UsageError(path + ": incomplete trace: " + std::to_string(found) + " rows, but " +
                     manifest + " (written with it by tsrl eval --trace) says " +
                     std::to_string(rows) +
                     "; the file was cut short. Rerun tsrl eval --trace to write it again");
  throw UsageError(path + ": does not match " + manifest + " (its SHA-256 differs; " +
                   std::to_string(found) + " rows, " + std::to_string(rows) +
                   " recorded): it was edited or rewritten since. Rerun tsrl eval --trace, or "
                   "delete " +
                   manifest + " to replay the file unchecked");
}

void CheckTraceComplete(const std::string& dir) {
  const std::optional<TraceManifest> manifest = ReadTraceManifest(dir);
  if (!manifest) {
    log::Warn(
        "{} has no {} (written by an older tsrl): a file cut short or edited cannot be detected; "
        "rerun tsrl eval --trace to add it",
        dir, kTraceManifestFile);
    return;
  }
  if (manifest->status != "complete")
    throw UsageError(JoinPath(dir, kTraceManifestFile) + ": status '" + manifest->status +
                     "', not complete");
  CheckAgainstManifest(JoinPath(dir, "steps.csv"), manifest->steps_rows,
                       manifest->steps_csv_sha256);
  CheckAgainstManifest(JoinPath(dir, "events.csv"), manifest->events_rows,
                       manifest->events_csv_sha256);
}

// "SFG_u20" -> ("SFG", 20), so u5 sorts before u20; other names sort as they are, first.
std::pair<std::string, int> MethodAndUavs(const std::string& folder) {
  static const std::regex pattern("^(.*)_u([0-9]{1,6})$");
  std::smatch m;
  if (!std::regex_match(folder, m, pattern)) return {folder, -1};
  return {m[1].str(), std::stoi(m[2].str())};
}

}  // namespace

std::vector<std::string> FindTraceFolders(const std::string& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw UsageError("--trace: '" + dir + "' is not a folder (write one with tsrl eval --trace)");
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (!entry.is_directory()) continue;
    const std::string name = entry.path().filename().string();
    const bool steps = FileExists(JoinPath(entry.path().string(), "steps.csv"));
    const bool events = FileExists(JoinPath(entry.path().string(), "events.csv"));
    if (steps != events)
      throw UsageError(JoinPath(JoinPath(dir, name), steps ? "events.csv" : "steps.csv") +
                       ": missing (a trace folder holds steps.csv and events.csv)");
    if (steps) names.push_back(name);
  }
  if (names.empty())
    throw UsageError("--trace: '" + dir +
                     "' holds no trace folders (<method>_u<uavs>/steps.csv and events.csv, "
                     "docs/formats.md §7); write them with tsrl eval --trace " +
                     dir);
  std::sort(names.begin(), names.end(), [](const std::string& a, const std::string& b) {
    return MethodAndUavs(a) < MethodAndUavs(b);
  });
  return names;
}

ReplayTrace ReadTrace(const std::string& dir, const std::string& name) {
  ReplayTrace trace;
  trace.name = name;
  bool any_position = false;
  CheckTraceComplete(dir);
  const std::string steps_path = JoinPath(dir, "steps.csv");
  const std::string events_path = JoinPath(dir, "events.csv");
  auto steps = ReadSteps(steps_path, &trace, &any_position);
  CheckInterrupt();
  auto events = ReadEvents(events_path, &trace, &any_position);
  CheckInterrupt();
  for (auto& [key, rows] : steps)
    trace.episodes.push_back(BuildEpisode(steps_path, key, std::move(rows)));
  for (auto& [key, rows] : events) {
    auto it = std::find_if(
        trace.episodes.begin(), trace.episodes.end(),
        [&key](const ReplayEpisode& e) { return e.date == key.first && e.seed == key.second; });
    if (it == trace.episodes.end())
      throw UsageError(events_path + ":" + std::to_string(rows.front().line) + ": episode " +
                       key.first + " seed " + std::to_string(key.second) +
                       " has no rows in steps.csv");
    EpisodeEvents(events_path, &*it).Apply(std::move(rows));
  }
  for (auto& e : trace.episodes)
    if (e.carried.empty()) e.carried.assign(e.lng_e6.size(), -1);  // an episode without events
  if (trace.episodes.empty()) throw UsageError(steps_path + ": no rows");
  log::Debug("read {}: {} episodes", dir, trace.episodes.size());
  return trace;
}

}  // namespace tsrl
