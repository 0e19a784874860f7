#include "core/eval/trace.h"

#include <algorithm>

#include "core/util/csv.h"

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

}  // namespace tsrl
