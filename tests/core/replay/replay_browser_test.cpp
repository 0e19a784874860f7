// The replay page in a real browser: a synthetic city's trace through `tsrl eval --trace` and
// `tsrl replay`, opened from disk by headless Chromium at the step the URL fragment names. Offline
// (as here) the page must draw its lng/lat grid and everything else exactly as the trace says.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <regex>
#include <set>

#include "core/util/atomic_file.h"
#include "core/util/strings.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using Rows = std::vector<std::vector<std::string>>;

constexpr const char* kChromium = "/usr/bin/chromium";
constexpr const char* kLeaflet = "/usr/share/javascript/leaflet/leaflet.js";
constexpr const char* kMethod = "DFG_u3";
constexpr int kDay = 1;  // the second (date, seed) episode: seed 1
constexpr int kUav = 1;

struct Browser {
  int exit_code = -1;
  std::string out, err;
};

// Headless Chromium on a fresh profile, with the network services that would otherwise dial out
// of a closed network switched off (docs/replay.md §4).
Browser RunChromium(const std::vector<std::string>& args) {
  testing::TempDir profile, io;
  std::string command = "timeout 60 " + std::string(kChromium) +
                        " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
                        " --disable-background-networking --disable-component-update"
                        " --disable-sync --virtual-time-budget=5000 --user-data-dir=" +
                        profile.path();
  for (const auto& a : args) command += " " + ShellQuote(a);
  command += " >" + io.File("out") + " 2>" + io.File("err");
  Browser b;
  b.exit_code = std::system(command.c_str());
  b.out = testing::ReadText(io.File("out"));
  b.err = testing::ReadText(io.File("err"));
  return b;
}

// The attributes of every <div> whose `attribute` (e.g. class) holds the word `word`, in
// document order.
std::vector<std::map<std::string, std::string>> Elements(const std::string& dom,
                                                         const std::string& attribute_name,
                                                         const std::string& word) {
  static const std::regex tag("<div [^>]*>"), attribute("([a-z-]+)=\"([^\"]*)\"");
  std::vector<std::map<std::string, std::string>> found;
  for (std::sregex_iterator t(dom.begin(), dom.end(), tag), end; t != end; ++t) {
    std::map<std::string, std::string> attributes;
    const std::string text = t->str();
    for (std::sregex_iterator a(text.begin(), text.end(), attribute); a != end; ++a)
      attributes[(*a)[1].str()] = (*a)[2].str();
    const auto words = Split(attributes[attribute_name], ' ');
    if (std::find(words.begin(), words.end(), word) != words.end()) found.push_back(attributes);
  }
  return found;
}

// What events.csv says up to the end of a step (docs/replay.md §3: the events up to its t_min,
// dispatch decisions only before it, as they are made at the start of a step).
struct Expected {
  std::map<std::string, std::string> task_state;  // task id -> open, assigned, done, expired
  int delivered = 0;
  std::string carried = "none";  // by kUav
};

Expected FromEvents(const Rows& events, const std::string& date, const std::string& seed,
                    double t_end) {
  static const std::map<std::string, std::string> kTaskStates = {{"sensing_open", "open"},
                                                                 {"sensing_dropped", "open"},
                                                                 {"sensing_assigned", "assigned"},
                                                                 {"sensing_done", "done"},
                                                                 {"sensing_expired", "expired"}};
  Expected x;
  for (size_t k = 1; k < events.size(); ++k) {
    const auto& e = events[k];
    const double t = std::stod(e[2]);
    if (e[0] != date || e[1] != seed || t > t_end || (e[4] == "sensing_assigned" && t == t_end))
      continue;
    if (kTaskStates.count(e[4])) x.task_state[e[6]] = kTaskStates.at(e[4]);
    if (e[4] == "order_delivered") ++x.delivered;
    if (e[3] != std::to_string(kUav)) continue;
    if (e[4] == "order_assigned") x.carried = e[5];
    if (e[4] == "order_delivered" || e[4] == "order_returned") x.carried = "none";
  }
  return x;
}

class ReplayBrowser : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!FileExists(kChromium)) GTEST_SKIP() << kChromium << " absent (Debian package chromium)";
    if (!FileExists(kLeaflet)) GTEST_SKIP() << kLeaflet << " absent (Debian package libjs-leaflet)";
    // One val day, two seeds: the day picker has two (date, seed) episodes.
    testing::MakeSyntheticCity(city_.path(), 3);
    auto eval = testing::RunTsrl({"eval", "--data", city_.path(), "--baseline", "SFG,DFG", "--uavs",
                                  "3", "--split", "val", "--seeds", "0,1", "--trace", trace_.path(),
                                  "--out", eval_.path()});
    ASSERT_EQ(eval.exit_code, 0) << eval.err;
    auto replay = testing::RunTsrl(
        {"replay", "--trace", trace_.path(), "--data", city_.path(), "--out", site_.path()});
    ASSERT_EQ(replay.exit_code, 0) << replay.err;
    steps_ = testing::ReadCsvRows(trace_.File(std::string(kMethod) + "/steps.csv"));
    events_ = testing::ReadCsvRows(trace_.File(std::string(kMethod) + "/events.csv"));
    std::set<std::pair<std::string, std::string>> days;  // the page's days, sorted
    for (size_t k = 1; k < steps_.size(); ++k) days.insert({steps_[k][0], steps_[k][1]});
    ASSERT_EQ(days.size(), 2u);
    std::tie(date_, seed_) = *std::next(days.begin(), kDay);
    for (size_t k = 1; k < steps_.size(); ++k)
      if (steps_[k][0] == date_ && steps_[k][1] == seed_ && steps_[k][3] == "0")
        step_end_.push_back(std::stod(steps_[k][2]));
  }

  // The first step at which the tasks are in the most different states, so the check sees
  // every kind of task marker the episode has.
  int RichestStep() const {
    int best = 0;
    size_t best_kinds = 0;
    for (size_t s = 0; s < step_end_.size(); ++s) {
      std::set<std::string> kinds;
      for (const auto& [task, state] : FromEvents(events_, date_, seed_, step_end_[s]).task_state)
        kinds.insert(state);
      if (kinds.size() > best_kinds) best = int(s), best_kinds = kinds.size();
    }
    return best;
  }

  std::string Url(int step) const {
    return "file://" + site_.File("index.html") + "#method=" + kMethod +
           "&day=" + std::to_string(kDay) + "&step=" + std::to_string(step) +
           "&uav=" + std::to_string(kUav);
  }

  std::vector<const std::vector<std::string>*> StepRows(int step) const {
    std::vector<const std::vector<std::string>*> rows;
    for (size_t k = 1; k < steps_.size(); ++k)
      if (steps_[k][0] == date_ && steps_[k][1] == seed_ &&
          std::stod(steps_[k][2]) == step_end_[step])
        rows.push_back(&steps_[k]);
    return rows;
  }

  testing::TempDir city_, trace_, eval_, site_;
  Rows steps_, events_;
  std::string date_, seed_;
  std::vector<double> step_end_;
};

TEST_F(ReplayBrowser, ShowsTheFleetTasksAndDeliveriesOfTheStepInTheUrl) {
  const int step = RichestStep();
  Browser b = RunChromium({"--enable-logging=stderr", "--v=0", "--dump-dom", Url(step)});
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const std::string& dom = b.out;
  EXPECT_THAT(b.err, Not(HasSubstr("Uncaught")));
  EXPECT_THAT(dom, HasSubstr("<pre id=\"errors\" hidden=\"\"></pre>"));
  EXPECT_THAT(dom, HasSubstr("data-ready=\"1\""));
  EXPECT_THAT(dom, HasSubstr("data-basemap=\"grid\""));  // no tiles offline
  EXPECT_THAT(dom, HasSubstr("data-step=\"" + std::to_string(step) + "\""));
  EXPECT_FALSE(Elements(dom, "class", "grid-label").empty());

  const auto rows = StepRows(step);
  const auto uavs = Elements(dom, "class", "uav-marker");
  ASSERT_EQ(uavs.size(), rows.size());
  ASSERT_EQ(uavs.size(), 3u);
  for (const auto* row : rows) {
    const auto& marker = uavs[std::stoul((*row)[3])];
    EXPECT_EQ(marker.at("data-uav"), (*row)[3]);
    EXPECT_EQ(marker.at("data-status"), (*row)[4]) << "UAV " << (*row)[3];
    EXPECT_NEAR(std::stod(marker.at("data-lng")), std::stod((*row)[7]), 1e-9);
    EXPECT_NEAR(std::stod(marker.at("data-lat")), std::stod((*row)[8]), 1e-9);
  }

  const Expected x = FromEvents(events_, date_, seed_, step_end_[step]);
  const auto tasks = Elements(dom, "class", "task-marker");
  ASSERT_FALSE(tasks.empty());
  std::set<std::string> kinds, ids;
  for (const auto& task : tasks) {
    ids.insert(task.at("data-task"));
    auto it = x.task_state.find(task.at("data-task"));
    EXPECT_EQ(task.at("data-state"), it == x.task_state.end() ? "hidden" : it->second)
        << "task " << task.at("data-task");
    kinds.insert(task.at("data-state"));
  }
  EXPECT_EQ(ids.size(), tasks.size());
  EXPECT_EQ(ids.size(), FromEvents(events_, date_, seed_, step_end_.back()).task_state.size());
  EXPECT_GE(kinds.size(), 3u) << "the chosen step shows too few kinds of task";

  int shown = 0;
  for (const auto& d : Elements(dom, "class", "delivery-marker"))
    shown += d.at("data-shown") == "1";
  EXPECT_EQ(shown, x.delivered);

  const auto& selected = *rows[kUav];
  ASSERT_EQ(selected[3], std::to_string(kUav));
  const auto panel = Elements(dom, "id", "uav-info");
  ASSERT_EQ(panel.size(), 1u);
  EXPECT_EQ(panel[0].at("data-uav"), std::to_string(kUav));
  EXPECT_EQ(panel[0].at("data-status"), selected[4]);
  EXPECT_EQ(panel[0].at("data-order"), x.carried);
  const double battery_kj = std::llround(std::stod(selected[15]) * 10) / 10.0;  // as the page
  EXPECT_THAT(dom, HasSubstr("battery " + FormatFixed(battery_kj, 1) + " kJ"));
}

TEST_F(ReplayBrowser, ScreenshotOfAStepIsATestArtefact) {
  const std::string dir = std::string(TSRL_BINARY_DIR) + "/test-artifacts";
  EnsureDirectory(dir);
  const std::string png = dir + "/replay.png";
  std::remove(png.c_str());
  Browser b = RunChromium({"--window-size=1280,800", "--screenshot=" + png, Url(RichestStep())});
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const std::string image = testing::ReadText(png);
  ASSERT_GT(image.size(), 20000u) << png;  // a page with a map, not a blank one
  EXPECT_EQ(image.substr(1, 3), "PNG");
}

// Strings from the data are text on the page, never markup (docs/replay.md §2). Each payload
// would mark the body if its script ran: an order id, a date and a trace folder name as an image
// whose onerror runs, the city name (the title) as a script that ends the script it is in, and
// the tile URL (Leaflet's attribution is HTML) as another image.
TEST(ReplayBrowserInjection, StringsFromTheDataAreShownAsTextAndRunNoScript) {
  if (!FileExists(kChromium)) GTEST_SKIP() << kChromium << " absent (Debian package chromium)";
  if (!FileExists(kLeaflet)) GTEST_SKIP() << kLeaflet << " absent (Debian package libjs-leaflet)";
  auto payload = [](const std::string& what) {
    return "<img src=x onerror=document.body.dataset.pwned" + what + "=1>";
  };
  const std::string city_name = "</script><script>document.body.dataset.pwnedCity=1</script>";
  const std::string date = payload("Date"), order = payload("Order");
  const std::string folder = payload("Folder") + "_u2";
  testing::TempDir city, trace, site;
  // The trace's depot, so that --data accepts the trace.
  testing::MakeSyntheticCity(city.path(), 3, "hangzhou",
                             {"city.name=" + city_name, "city.depot=[120.2, 30.3]"});
  // Two UAVs, two steps; UAV 1 carries the order through step 0 and delivers it in step 1.
  const std::string steps =
      "date,seed,t_min,uav,status,x_m,y_m,lng,lat,airspeed_mpm,groundspeed_mpm,flight_min,"
      "wind_u_ms,wind_v_ms,energy_j,battery_kj\n"
      "D,0,365,0,IDLE,0.00,0.00,120.200000,30.300000,0,0,0,1.5,-2.25,0,1000\n"
      "D,0,365,1,DELIVERING,100.00,0.00,120.201038,30.300000,500,480,5,1.5,-2.25,9500,990\n"
      "D,0,370,0,IDLE,0.00,0.00,120.200000,30.300000,0,0,0,2,-2,0,1000\n"
      "D,0,370,1,RETURNING,200.00,0.00,120.202076,30.300000,500,490,5,2,-2,9500,981\n";
  const std::string events =
      "date,seed,t_min,uav,event,order_id,task_id,x_m,y_m,lng,lat\n"
      "D,0,360,1,order_assigned,O,,0.00,0.00,120.2,30.3\n"
      "D,0,368,1,order_delivered,O,,250.00,0.00,120.2026,30.3001\n";
  auto fill = [&](std::string text) {
    text = std::regex_replace(text, std::regex("\nD,"), "\n" + date + ",");
    return std::regex_replace(text, std::regex(",O,"), "," + order + ",");
  };
  EnsureDirectory(trace.File(folder));
  testing::WriteText(trace.File(folder + "/steps.csv"), fill(steps));
  testing::WriteText(trace.File(folder + "/events.csv"), fill(events));
  auto replay = testing::RunTsrl(
      {"replay", "--trace", trace.path(), "--data", city.path(), "--tiles",
       "https://127.0.0.1:9/{z}/{x}/{y}.png?" + payload("Tiles"), "--out", site.path()});
  ASSERT_EQ(replay.exit_code, 0) << replay.err;

  Browser b = RunChromium({"--enable-logging=stderr", "--v=0", "--dump-dom",
                           "file://" + site.File("index.html") + "#step=0&uav=1"});
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const std::string& dom = b.out;
  EXPECT_THAT(dom, HasSubstr("data-ready=\"1\""));
  EXPECT_THAT(dom, HasSubstr("<pre id=\"errors\" hidden=\"\"></pre>"));
  EXPECT_THAT(b.err, Not(HasSubstr("Uncaught")));
  for (const char* what : {"City", "Date", "Order", "Folder", "Tiles"})
    EXPECT_EQ(dom.find("data-pwned-" + ToLower(what)), std::string::npos)
        << "the script in the " << what << " ran";
  EXPECT_EQ(dom.find("<img src=\"x\""), std::string::npos) << "a string became an element";

  auto text = [](const std::string& s) {  // as the DOM serialises a text node
    return std::regex_replace(std::regex_replace(s, std::regex("<"), "&lt;"), std::regex(">"),
                              "&gt;");
  };
  const std::string title = "tsrl replay: " + text(city_name) + " (synthetic)";
  EXPECT_THAT(dom, HasSubstr("<title>" + title + "</title>"));
  EXPECT_THAT(dom, HasSubstr("<h1 id=\"title\">" + title + "</h1>"));
  EXPECT_THAT(dom, HasSubstr("<option value=\"0\">" + text(folder) + "</option>"));
  EXPECT_THAT(dom, HasSubstr("<option value=\"0\">" + text(date) + " \u00b7 seed 0</option>"));
  EXPECT_THAT(dom, HasSubstr("<span id=\"clock\">" + text(date) + " 06:05  step 0/1</span>"));
  EXPECT_THAT(dom, HasSubstr("carrying order " + text(order) + "<br>"));
}

}  // namespace
}  // namespace tsrl
