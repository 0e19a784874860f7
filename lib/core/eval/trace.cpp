#include "core/eval/trace.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>

#include "core/util/atomic_file.h"
#include "core/util/build_info.h"
#include "core/util/csv.h"
#include "core/util/error.h"

namespace tsrl {

TraceRecorder::TraceRecorder(const DayScenario& day)
    : day_(day),
      projection_(day.depot),
      prefix_(FormatIsoDate(day.date) + "," + std::to_string(day.seed) + ",") {
  tasks_by_opening_.resize(day.tasks.size());
  for (size_t j = 0; j < day.tasks.size(); ++j) tasks_by_opening_[j] = static_cast<int>(j);
  std::stable_sort(tasks_by_opening_.begin(), tasks_by_opening_.end(), [&day](int a, int b) {
    return day.tasks[a].window_start < day.tasks[b].window_start;
  });
}

std::string TraceRecorder::StepsHeader() {
  return CsvHeader({"date", "seed", "t_min", "uav", "status", "x_m", "y_m", "lng", "lat",
                    "airspeed_mpm", "groundspeed_mpm", "flight_min", "wind_u_ms", "wind_v_ms",
                    "energy_j", "battery_kj"});
}

std::string TraceRecorder::EventsHeader() {
  return CsvHeader(
      {"date", "seed", "t_min", "uav", "event", "order_id", "task_id", "x_m", "y_m", "lng", "lat"});
}

void TraceRecorder::OnEvent(const SimEvent& event) { pending_.push_back({event}); }

// The windows that opened by the end of this step go before the step's other events, so that a
// task opening at the very time it is assigned is open before it is taken (docs/model.md §8.1).
void TraceRecorder::QueueOpenedTasks(double t_end) {
  std::vector<PendingEvent> opened;
  for (; opened_ < tasks_by_opening_.size(); ++opened_) {
    const SensingTask& task = day_.tasks[tasks_by_opening_[opened_]];
    if (task.window_start > t_end) break;
    SimEvent e;
    e.t_min = task.window_start;
    e.task = tasks_by_opening_[opened_];
    e.pos = task.pos;
    opened.push_back({e, true});
  }
  pending_.insert(pending_.begin(), opened.begin(), opened.end());
}

void TraceRecorder::FlushEvents() {
  std::stable_sort(
      pending_.begin(), pending_.end(),
      [](const PendingEvent& a, const PendingEvent& b) { return a.event.t_min < b.event.t_min; });
  for (const auto& [e, opens_task] : pending_) {
    // Task and order events carry their exact source coordinates (coverage cells are computed
    // from the task's lng/lat, so recomputing phi from the trace needs them unrounded).
    LngLat ll =
        e.task >= 0 && e.type != EventType::kForcedReturn ? day_.tasks[e.task].lnglat
        : e.order >= 0 && (e.type == EventType::kOrderDelivered || e.type == EventType::kOrderLate)
            ? day_.orders[e.order].source->stop
            : projection_.ToLngLat(e.pos.x, e.pos.y);
    CsvLine line;
    line.Add(e.t_min).Add(e.uav).Add(opens_task ? "sensing_open" : EventTypeName(e.type));
    line.Add(e.order >= 0 ? std::string_view(day_.orders[e.order].source->order_id)
                          : std::string_view());
    if (e.task >= 0)
      line.Add(e.task);
    else
      line.Add("");
    line.AddFixed(e.pos.x, 2).AddFixed(e.pos.y, 2).Add(ll.lng).Add(ll.lat);
    events_ += prefix_ + line.Finish();
  }
  pending_.clear();
}

void TraceRecorder::OnMicroStepEnd(const SensingEnv& env) {
  QueueOpenedTasks(env.now());
  FlushEvents();
  const Vec2 wind = day_.wind_ms[env.step() - 1];
  for (int i = 0; i < env.num_uavs(); ++i) {
    const UavStepStats& s = env.uav_step(i);
    Vec2 p = env.uav_position(i);
    LngLat ll = projection_.ToLngLat(p.x, p.y);
    steps_ += prefix_ + CsvLine()
                            .Add(env.now())
                            .Add(i)
                            .Add(UavStatusName(env.uav_status(i)))
                            .AddFixed(p.x, 2)
                            .AddFixed(p.y, 2)
                            .AddFixed(ll.lng, 6)
                            .AddFixed(ll.lat, 6)
                            .AddFixed(s.airspeed_mpm, 3)
                            .AddFixed(s.groundspeed_mpm, 3)
                            .Add(s.flight_min)
                            .AddFixed(wind.x, 4)
                            .AddFixed(wind.y, 4)
                            .Add(s.energy_j)
                            .Add(env.uav_battery_j(i) / 1000)
                            .Finish();
  }
}

void WriteTraceManifest(const std::string& dir, const TraceManifest& m) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "status" << YAML::Value << m.status;
  out << YAML::Key << "episodes" << YAML::Value << m.episodes;
  out << YAML::Key << "steps_rows" << YAML::Value << m.steps_rows;
  out << YAML::Key << "events_rows" << YAML::Value << m.events_rows;
  out << YAML::Key << "steps_csv_sha256" << YAML::Value << m.steps_csv_sha256;
  out << YAML::Key << "events_csv_sha256" << YAML::Value << m.events_csv_sha256;
  out << YAML::Key << "tsrl_version" << YAML::Value << YAML::DoubleQuoted << m.tsrl_version;
  out << YAML::EndMap;
  WriteFileAtomically(JoinPath(dir, kTraceManifestFile),
                      "# written by tsrl eval --trace after steps.csv and events.csv "
                      "(docs/formats.md section 7.3)\n" +
                          std::string(out.c_str()) + "\n");
}

std::optional<TraceManifest> ReadTraceManifest(const std::string& dir) {
  const std::string path = JoinPath(dir, kTraceManifestFile);
  if (!FileExists(path)) return std::nullopt;
  RejectDirectory(path);
  TraceManifest m;
  try {
    const YAML::Node node = YAML::LoadFile(path);
    auto required = [&](const char* key) {
      if (!node[key]) throw UsageError(path + ": missing key " + key);
      return node[key];
    };
    m.status = required("status").as<std::string>();
    m.episodes = required("episodes").as<int64_t>();
    m.steps_rows = required("steps_rows").as<int64_t>();
    m.events_rows = required("events_rows").as<int64_t>();
    m.steps_csv_sha256 = required("steps_csv_sha256").as<std::string>();
    m.events_csv_sha256 = required("events_csv_sha256").as<std::string>();
    m.tsrl_version = node["tsrl_version"].as<std::string>("");
  } catch (const YAML::Exception& e) {
    throw UsageError(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  return m;
}

void TraceWriter::CountedFile::Write(std::string_view text) {
  file.Write(text);
  hash.Update(text);
  lines += std::count(text.begin(), text.end(), '\n');
}

TraceWriter::TraceWriter(std::string dir, std::vector<std::string> folder_of_job)
    : dir_(std::move(dir)), folder_of_job_(std::move(folder_of_job)) {}

void TraceWriter::Add(size_t job, std::string steps, std::string events) {
  std::lock_guard<std::mutex> lock(mutex_);
  waiting_[job] = {std::move(steps), std::move(events)};
  for (auto it = waiting_.find(next_); it != waiting_.end(); it = waiting_.find(next_)) {
    Open(folder_of_job_[next_]);
    steps_->Write(it->second.first);
    events_->Write(it->second.second);
    ++open_episodes_;
    waiting_.erase(it);
    ++next_;
  }
}

void TraceWriter::Finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (next_ != folder_of_job_.size()) throw RuntimeError("trace: episodes missing (internal)");
  Commit();
}

void TraceWriter::Open(const std::string& folder) {
  if (folder == open_) return;
  Commit();
  const std::string dir = JoinPath(dir_, folder);
  EnsureDirectory(dir);
  steps_ = std::make_unique<CountedFile>(JoinPath(dir, "steps.csv"));
  events_ = std::make_unique<CountedFile>(JoinPath(dir, "events.csv"));
  steps_->Write(TraceRecorder::StepsHeader());
  events_->Write(TraceRecorder::EventsHeader());
  open_ = folder;
  open_episodes_ = 0;
}

void TraceWriter::Commit() {
  if (!steps_) return;
  steps_->file.Commit();
  events_->file.Commit();
  TraceManifest manifest;
  manifest.episodes = open_episodes_;
  manifest.steps_rows = steps_->lines - 1;
  manifest.events_rows = events_->lines - 1;
  manifest.steps_csv_sha256 = steps_->hash.HexDigest();
  manifest.events_csv_sha256 = events_->hash.HexDigest();
  manifest.tsrl_version = TsrlVersion();
  WriteTraceManifest(JoinPath(dir_, open_), manifest);
  steps_.reset();
  events_.reset();
  open_.clear();
}

void RequireTraceFolder(const std::string& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.starts_with(".")) continue;  // the lock
    if (!entry.is_directory() || !FileExists(JoinPath(entry.path().string(), "steps.csv")))
      throw UsageError("--trace '" + dir + "' holds '" + name +
                       "', which is not a trace: traces go into a new or empty folder or one "
                       "of earlier traces; choose another --trace");
  }
  if (ec) throw UsageError("cannot read --trace '" + dir + "': " + ec.message());
}

}  // namespace tsrl
