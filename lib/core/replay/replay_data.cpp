#include "core/replay/replay_data.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "core/sim/types.h"
#include "core/util/build_info.h"

namespace tsrl {

namespace {

using nlohmann::json;

// JSON text that stays inside the script it is part of, even pasted into an HTML <script>
// element: `<`, `>` and `&` (which could spell `</script>` or `<!--`) and U+2028, U+2029 (line
// ends to pre-2019 JavaScript) become \u escapes. Outside strings JSON has none of them, so only
// strings change, and they read back the same.
std::string ScriptSafeJson(const json& value) {
  const std::string text = value.dump(-1, ' ', false, json::error_handler_t::replace);
  std::string out;
  out.reserve(text.size());
  for (size_t k = 0; k < text.size(); ++k) {
    const char c = text[k];
    if (c == '<' || c == '>' || c == '&') {
      out += fmt::format("\\u{:04x}", int(c));
    } else if (c == '\xe2' && text.compare(k + 1, 2, "\x80\xa8") == 0) {
      out += "\\u2028";
      k += 2;
    } else if (c == '\xe2' && text.compare(k + 1, 2, "\x80\xa9") == 0) {
      out += "\\u2029";
      k += 2;
    } else {
      out += c;
    }
  }
  return out;
}

// Integers keep the file small: the page divides them back (docs/replay.md §3).
json Scaled(const std::vector<double>& values, double scale) {
  json out = json::array();
  for (double v : values) out.push_back(std::llround(v * scale));
  return out;
}

json Offsets(const std::vector<int64_t>& values, int64_t origin) {
  json out = json::array();
  for (int64_t v : values) out.push_back(v - origin);
  return out;
}

json TasksJson(const std::vector<ReplayTask>& tasks, int64_t lng0, int64_t lat0) {
  json out = json::array();
  for (const auto& t : tasks) {
    json changes = json::array();
    for (const auto& c : t.changes) changes.push_back({c.step, int(c.state), c.uav});
    out.push_back(
        {{"id", t.id}, {"lng", t.lng_e6 - lng0}, {"lat", t.lat_e6 - lat0}, {"changes", changes}});
  }
  return out;
}

json DeliveriesJson(const ReplayEpisode& e, int64_t lng0, int64_t lat0) {
  json step = json::array(), lng = json::array(), lat = json::array(), uav = json::array(),
       order = json::array(), by_step = json::array();
  for (const auto& d : e.deliveries) {
    step.push_back(d.step);
    lng.push_back(d.lng_e6 - lng0);
    lat.push_back(d.lat_e6 - lat0);
    uav.push_back(d.uav);
    order.push_back(d.order);
  }
  size_t done = 0;
  for (int s = 0; s < e.num_steps(); ++s) {
    while (done < e.deliveries.size() && e.deliveries[done].step <= s) ++done;
    by_step.push_back(done);
  }
  return {{"step", step}, {"lng", lng},     {"lat", lat},
          {"uav", uav},   {"order", order}, {"by_step", by_step}};
}

json EpisodeJson(const ReplayEpisode& e, int64_t lng0, int64_t lat0) {
  json status = json::array();
  for (uint8_t s : e.status) status.push_back(s);
  return {{"uavs", e.num_uavs},
          {"t_min", e.t_min},
          {"wind_cms", Scaled(e.wind_ms, kWindScale)},
          {"lng", Offsets(e.lng_e6, lng0)},
          {"lat", Offsets(e.lat_e6, lat0)},
          {"status", status},
          {"battery_dkj", Scaled(e.battery_kj, kBatteryScale)},
          {"airspeed_mpm", Scaled(e.airspeed_mpm, kSpeedScale)},
          {"groundspeed_mpm", Scaled(e.groundspeed_mpm, kSpeedScale)},
          {"order", e.carried},
          {"orders", e.orders},
          {"tasks", TasksJson(e.tasks, lng0, lat0)},
          {"deliveries", DeliveriesJson(e, lng0, lat0)}};
}

// Every UAV starts the day full (docs/model.md §2.2), so the largest battery in the trace is the
// capacity the page shows charge against.
double BatteryCapacityKj(const ReplayTrace& trace) {
  double best = 0;
  for (const auto& e : trace.episodes)
    for (double b : e.battery_kj) best = std::max(best, b);
  return best;
}

json MethodJson(const ReplayTrace& trace, const std::vector<std::pair<std::string, uint64_t>>& days,
                int64_t lng0, int64_t lat0) {
  json episodes = json::array();
  for (const auto& [date, seed] : days) {
    auto it =
        std::find_if(trace.episodes.begin(), trace.episodes.end(),
                     [&](const ReplayEpisode& e) { return e.date == date && e.seed == seed; });
    episodes.push_back(it == trace.episodes.end() ? json(nullptr) : EpisodeJson(*it, lng0, lat0));
  }
  return {{"name", trace.name}, {"battery_kj", BatteryCapacityKj(trace)}, {"episodes", episodes}};
}

}  // namespace

std::vector<std::pair<std::string, uint64_t>> ReplayDays(const std::vector<ReplayTrace>& traces) {
  std::set<std::pair<std::string, uint64_t>> days;
  for (const auto& t : traces)
    for (const auto& e : t.episodes) days.insert({e.date, e.seed});
  return {days.begin(), days.end()};
}

std::string ReplayDataJs(const ReplayScene& scene) {
  const int64_t lng0 = std::llround(scene.depot.lng * 1e6),
                lat0 = std::llround(scene.depot.lat * 1e6);
  const auto days = ReplayDays(scene.traces);
  json statuses = json::array(), task_states = json::array(), day_list = json::array(),
       methods = json::array();
  for (int s = 0; s < kNumUavStatuses; ++s) statuses.push_back(UavStatusName(UavStatus(s)));
  for (int s = 0; s < kNumReplayTaskStates; ++s)
    task_states.push_back(ReplayTaskStateName(ReplayTaskState(s)));
  // Seeds as text: JavaScript numbers hold integers exactly only up to 2^53.
  for (const auto& [date, seed] : days)
    day_list.push_back({{"date", date}, {"seed", std::to_string(seed)}});
  for (const auto& trace : scene.traces) methods.push_back(MethodJson(trace, days, lng0, lat0));
  json data = {
      {"format", 1},
      {"title", scene.title},
      {"tsrl_version", TsrlVersion()},
      {"city",
       {{"name", scene.city},
        {"synthetic", scene.synthetic ? json(*scene.synthetic) : json(nullptr)},
        {"box", {scene.box.lng_min, scene.box.lat_min, scene.box.lng_max, scene.box.lat_max}},
        {"box_source", scene.box_source}}},
      {"depot", {scene.depot.lng, scene.depot.lat}},
      {"origin_e6", {lng0, lat0}},
      {"tiles", scene.tiles},
      {"statuses", statuses},
      {"task_states", task_states},
      {"days", day_list},
      {"methods", methods},
  };
  return "// Written by tsrl replay: the data of this replay site (docs/replay.md section 3).\n"
         "window.TSRL_REPLAY = " +
         ScriptSafeJson(data) + ";\n";
}

}  // namespace tsrl
