// tsrl replay: what the writer precomputes from a trace (docs/replay.md §3), and the command's
// outputs and bad-input errors. The page itself is tested in a browser (replay_browser_test.cpp).

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>

#include "core/eval/trace.h"
#include "core/replay/replay_data.h"
#include "core/replay/trace_reader.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/sha256.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr const char* kStepsHeader =
    "date,seed,t_min,uav,status,x_m,y_m,lng,lat,airspeed_mpm,groundspeed_mpm,flight_min,"
    "wind_u_ms,wind_v_ms,energy_j,battery_kj\n";
constexpr const char* kEventsHeader =
    "date,seed,t_min,uav,event,order_id,task_id,x_m,y_m,lng,lat\n";

// Two UAVs, three steps ending 06:05, 06:10, 06:15. UAV 1 carries order O1 and delivers it at
// 06:08; task 4 opens in step 0, is given to UAV 0 by the decision at 06:05 (the start of step
// 1) and done in step 2; task 7 opens and expires within step 1.
constexpr const char* kSteps =
    "2022-05-02,0,365,0,IDLE,0.00,0.00,120.200000,30.300000,0,0,0,1.5,-2.25,0,1000\n"
    "2022-05-02,0,365,1,DELIVERING,100.00,0.00,120.201038,30.300000,500,480.4,5,1.5,-2.25,9500,"
    "990.5\n"
    "2022-05-02,0,370,0,ASSIGNED,0.00,500.00,120.200000,30.304497,500,500,4,2,-2,9000,991\n"
    "2022-05-02,0,370,1,DELIVERING,200.00,0.00,120.202076,30.300000,500,490,5,2,-2,9500,981\n"
    "2022-05-02,0,375,0,RETURNING,0.00,900.00,120.200000,30.308094,500,500,5,2,-2,9000,982\n"
    "2022-05-02,0,375,1,RETURNING,150.00,0.00,120.201557,30.300000,500,510,5,2,-2,9500,971.5\n";
constexpr const char* kEvents =
    "2022-05-02,0,360,1,order_assigned,O1,,0.00,0.00,120.2,30.3\n"
    "2022-05-02,0,362.5,-1,sensing_open,,4,1000.00,1100.00,120.2103,30.3099\n"
    "2022-05-02,0,365,0,sensing_assigned,,4,1000.00,1100.00,120.2103,30.3099\n"
    "2022-05-02,0,366,-1,sensing_open,,7,-500.00,200.00,120.1948,30.3018\n"
    "2022-05-02,0,368,1,order_delivered,O1,,250.00,0.00,120.2026,30.3001\n"
    "2022-05-02,0,369,-1,sensing_expired,,7,-500.00,200.00,120.1948,30.3018\n"
    "2022-05-02,0,372,0,sensing_done,,4,1000.00,1100.00,120.2103,30.3099\n"
    "2022-05-02,0,380,0,charge_start,,,0.00,0.00,120.2,30.3\n";

void WriteTrace(const std::string& dir, const std::string& steps, const std::string& events) {
  EnsureDirectory(dir);
  testing::WriteText(JoinPath(dir, "steps.csv"), steps);
  testing::WriteText(JoinPath(dir, "events.csv"), events);
}

std::string UsageErrorOf(const std::string& dir) {
  try {
    ReadTrace(dir, "X_u2");
  } catch (const UsageError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ReplayTrace, LaysOutEveryUavsStepEndsStepMajor) {
  testing::TempDir tmp;
  WriteTrace(tmp.path(), std::string(kStepsHeader) + kSteps, std::string(kEventsHeader) + kEvents);
  ReplayTrace trace = ReadTrace(tmp.path(), "X_u2");
  ASSERT_EQ(trace.episodes.size(), 1u);
  const ReplayEpisode& e = trace.episodes[0];
  EXPECT_EQ(e.num_uavs, 2);
  EXPECT_THAT(e.t_min, ElementsAre(365, 370, 375));
  EXPECT_THAT(e.wind_ms, ElementsAre(1.5, -2.25, 2, -2, 2, -2));
  EXPECT_THAT(e.lng_e6,
              ElementsAre(120200000, 120201038, 120200000, 120202076, 120200000, 120201557));
  EXPECT_THAT(e.status, ElementsAre(0, 2, 1, 2, 3, 3));  // docs/model.md §3, in enum order
  EXPECT_THAT(e.battery_kj, ElementsAre(1000, 990.5, 991, 981, 982, 971.5));
  ASSERT_TRUE(trace.depot.has_value());
  EXPECT_DOUBLE_EQ(trace.depot->lng, 120.2);
  EXPECT_DOUBLE_EQ(trace.depot->lat, 30.3);
  EXPECT_DOUBLE_EQ(trace.lng_min, 120.1948);  // the extent includes the tasks
  EXPECT_DOUBLE_EQ(trace.lat_max, 30.3099);
}

// docs/replay.md §3: an event belongs to the first step ending at or after it, a decision to the
// step it starts; a task shows its last state of each step.
TEST(ReplayTrace, EventsBecomeTaskIntervalsCarriedOrdersAndDeliveriesPerStep) {
  testing::TempDir tmp;
  WriteTrace(tmp.path(), std::string(kStepsHeader) + kSteps, std::string(kEventsHeader) + kEvents);
  const ReplayEpisode e = ReadTrace(tmp.path(), "X_u2").episodes[0];
  EXPECT_THAT(e.orders, ElementsAre("O1"));
  EXPECT_THAT(e.carried, ElementsAre(-1, 0, -1, -1, -1, -1));
  ASSERT_EQ(e.deliveries.size(), 1u);
  EXPECT_EQ(e.deliveries[0].step, 1);
  EXPECT_EQ(e.deliveries[0].uav, 1);
  EXPECT_EQ(e.deliveries[0].lng_e6, 120202600);
  ASSERT_EQ(e.tasks.size(), 2u);
  const ReplayTask& four = e.tasks[0];
  EXPECT_EQ(four.id, 4);
  EXPECT_EQ(four.lat_e6, 30309900);
  ASSERT_EQ(four.changes.size(), 3u);
  EXPECT_EQ(four.changes[0].step, 0);
  EXPECT_EQ(four.changes[0].state, ReplayTaskState::kOpen);
  EXPECT_EQ(four.changes[0].uav, -1);
  EXPECT_EQ(four.changes[1].step, 1);  // the decision at 06:05 starts step 1
  EXPECT_EQ(four.changes[1].state, ReplayTaskState::kAssigned);
  EXPECT_EQ(four.changes[1].uav, 0);
  EXPECT_EQ(four.changes[2].step, 2);
  EXPECT_EQ(four.changes[2].state, ReplayTaskState::kDone);
  const ReplayTask& seven = e.tasks[1];
  ASSERT_EQ(seven.changes.size(), 1u);  // opened and expired within step 1: expired
  EXPECT_EQ(seven.changes[0].step, 1);
  EXPECT_EQ(seven.changes[0].state, ReplayTaskState::kExpired);
}

TEST(ReplayTrace, DataFileHoldsOffsetsFromTheDepotAndPerStepCounts) {
  testing::TempDir tmp;
  WriteTrace(tmp.path(), std::string(kStepsHeader) + kSteps, std::string(kEventsHeader) + kEvents);
  ReplayScene scene;
  scene.traces.push_back(ReadTrace(tmp.path(), "X_u2"));
  scene.depot = *scene.traces[0].depot;
  scene.box = {30.29, 30.31, 120.19, 120.21};
  scene.box_source = "trace";
  const std::string js = ReplayDataJs(scene);
  const std::string head = "window.TSRL_REPLAY = ";
  ASSERT_NE(js.find(head), std::string::npos);
  const size_t begin = js.find(head) + head.size();
  auto data = nlohmann::json::parse(js.substr(begin, js.rfind(';') - begin));
  EXPECT_EQ(data["origin_e6"], nlohmann::json({120200000, 30300000}));
  EXPECT_EQ(data["days"][0]["date"], "2022-05-02");
  EXPECT_EQ(data["statuses"][2], "DELIVERING");
  const auto& method = data["methods"][0];
  EXPECT_EQ(method["name"], "X_u2");
  EXPECT_EQ(method["battery_kj"], 1000);  // the fullest battery in the trace
  const auto& ep = method["episodes"][0];
  EXPECT_EQ(ep["lng"], nlohmann::json({0, 1038, 0, 2076, 0, 1557}));
  EXPECT_EQ(ep["lat"], nlohmann::json({0, 0, 4497, 0, 8094, 0}));
  EXPECT_EQ(ep["battery_dkj"], nlohmann::json({10000, 9905, 9910, 9810, 9820, 9715}));
  EXPECT_EQ(ep["groundspeed_mpm"], nlohmann::json({0, 480, 500, 490, 500, 510}));
  EXPECT_EQ(ep["wind_cms"], nlohmann::json({150, -225, 200, -200, 200, -200}));
  EXPECT_EQ(ep["order"], nlohmann::json({-1, 0, -1, -1, -1, -1}));
  EXPECT_EQ(ep["deliveries"]["by_step"], nlohmann::json({0, 1, 1}));
  EXPECT_EQ(ep["tasks"][0]["changes"], nlohmann::json({{0, 0, -1}, {1, 1, 0}, {2, 2, 0}}));
  EXPECT_EQ(ep["tasks"][1]["lng"], -5200);
}

TEST(ReplayTrace, UnreadableTracesAreUsageErrorsNamingFileAndColumn) {
  testing::TempDir tmp;
  const std::string dir = tmp.File("X_u2");
  std::string steps = kStepsHeader;
  WriteTrace(dir, steps.replace(steps.find(",battery_kj"), 11, "") + kSteps, kEventsHeader);
  EXPECT_THAT(UsageErrorOf(dir), HasSubstr("steps.csv:1: missing required column battery_kj"));

  std::string bad_status = std::string(kStepsHeader) + kSteps;
  bad_status.replace(bad_status.find("RETURNING"), 9, "HOVERING");
  WriteTrace(dir, bad_status, kEventsHeader);
  EXPECT_THAT(UsageErrorOf(dir),
              HasSubstr("steps.csv:6: column status: unknown status 'HOVERING'"));

  std::string missing_row = std::string(kStepsHeader) + kSteps;
  missing_row.erase(missing_row.rfind("2022-05-02,0,375,1"));
  WriteTrace(dir, missing_row, kEventsHeader);
  EXPECT_THAT(UsageErrorOf(dir), HasSubstr("lacks rows of its last step"));

  WriteTrace(dir, std::string(kStepsHeader) + kSteps,
             std::string(kEventsHeader) + "2022-05-02,0,362,5,order_assigned,O1,,0,0,120.2,30.3\n");
  EXPECT_THAT(UsageErrorOf(dir), HasSubstr("events.csv:2: column uav: UAV 5, but steps.csv has "
                                           "UAVs 0-1"));

  WriteTrace(dir, std::string(kStepsHeader) + kSteps,
             std::string(kEventsHeader) + "2022-05-03,0,362,0,sensing_open,,1,0,0,120.2,30.3\n");
  EXPECT_THAT(UsageErrorOf(dir), HasSubstr("episode 2022-05-03 seed 0 has no rows in steps.csv"));
}

std::string Replaced(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? text : text.replace(at, from.size(), to);
}

// docs/replay.md §3: positions reach the page as integer micro-degree offsets and several columns
// as integers in a finer unit; a number beyond what they hold would arrive overflowed.
TEST(ReplayTrace, NumbersOutOfRangeAreUsageErrorsNamingFileLineAndColumn) {
  testing::TempDir tmp;
  const std::string steps = std::string(kStepsHeader) + kSteps;
  const std::string events = std::string(kEventsHeader) + kEvents;
  WriteTrace(tmp.path(), Replaced(steps, "120.201038", "1e308"), events);
  EXPECT_THAT(UsageErrorOf(tmp.path()),
              HasSubstr("steps.csv:3: column lng: expected a number in [-180, 180], got '1e308'"));
  WriteTrace(tmp.path(), Replaced(steps, "30.304497", "-90.5"), events);
  EXPECT_THAT(UsageErrorOf(tmp.path()),
              HasSubstr("steps.csv:4: column lat: expected a number in [-90, 90], got '-90.5'"));
  WriteTrace(tmp.path(), Replaced(steps, ",990.5", ",1e300"), events);
  EXPECT_THAT(UsageErrorOf(tmp.path()), HasSubstr("steps.csv:3: column battery_kj: expected a "
                                                  "number in [-900719925474099.2, "));
  WriteTrace(tmp.path(), Replaced(steps, ",-2.25,", ",-1e15,"), events);
  EXPECT_THAT(UsageErrorOf(tmp.path()), HasSubstr("steps.csv:2: column wind_v_ms: "));
  WriteTrace(tmp.path(), Replaced(steps, "2022-05-02,0,365,1,", "2022-05-02,0,365,4294967297,"),
             events);
  EXPECT_THAT(UsageErrorOf(tmp.path()),
              HasSubstr("steps.csv:3: column uav: expected an integer in [0, 2147483646], got "
                        "'4294967297'"));
  WriteTrace(tmp.path(), steps, Replaced(events, "30.3018", "inf"));
  EXPECT_THAT(UsageErrorOf(tmp.path()), HasSubstr("events.csv:5: column lat: expected a number"));
  WriteTrace(tmp.path(), steps, Replaced(events, "120.2026", "1e308"));
  EXPECT_THAT(UsageErrorOf(tmp.path()), HasSubstr("events.csv:6: column lng: expected a number in "
                                                  "[-180, 180], got '1e308'"));
  WriteTrace(tmp.path(), steps, Replaced(events, ",,7,", ",,99999999999,"));
  EXPECT_THAT(UsageErrorOf(tmp.path()), HasSubstr("events.csv:5: column task_id: expected an "
                                                  "integer in [0, 2147483646]"));
}

// Seeds are any uint64; JavaScript numbers would round those above 2^53, so the page gets text.
TEST(ReplayTrace, SeedsReachTheDataFileExactly) {
  testing::TempDir tmp;
  const std::string seed = "18446744073709551615";
  auto with_seed = [&](std::string text) {
    for (size_t at; (at = text.find("2022-05-02,0,")) != std::string::npos;)
      text.replace(at, 13, "2022-05-02," + seed + ",");
    return text;
  };
  WriteTrace(tmp.path(), with_seed(std::string(kStepsHeader) + kSteps),
             with_seed(std::string(kEventsHeader) + kEvents));
  ReplayScene scene;
  scene.traces.push_back(ReadTrace(tmp.path(), "X_u2"));
  EXPECT_EQ(scene.traces[0].episodes[0].seed, 18446744073709551615u);
  const std::string js = ReplayDataJs(scene);
  EXPECT_THAT(js, HasSubstr("\"days\":[{\"date\":\"2022-05-02\",\"seed\":\"" + seed + "\"}]"));
}

// Strings in replay-data.js cannot end the script they are in, even were it inlined in HTML,
// and read back unchanged.
TEST(ReplayTrace, DataFileStringsCannotEndTheirScript) {
  const std::string title = "</script><script>alert(1)</script><!-- \u2028\u2029 & done";
  ReplayScene scene;
  scene.title = title;
  scene.city = "a<b>c";
  const std::string js = ReplayDataJs(scene);
  for (const char* raw : {"</", "<!--", "<", ">", "&", "\u2028", "\u2029"})
    EXPECT_THAT(js, Not(HasSubstr(raw))) << raw;
  EXPECT_THAT(js, HasSubstr("\\u003c/script\\u003e"));
  const std::string head = "window.TSRL_REPLAY = ";
  const size_t begin = js.find(head) + head.size();
  auto data = nlohmann::json::parse(js.substr(begin, js.rfind(';') - begin));
  EXPECT_EQ(data["title"], title);
  EXPECT_EQ(data["city"]["name"], "a<b>c");
}

// A stand-in for Debian's libjs-leaflet, so these tests do not need it installed.
void WriteFakeLeaflet(const std::string& dir) {
  EnsureDirectory(JoinPath(dir, "images"));
  testing::WriteText(JoinPath(dir, "leaflet.js"), "/* leaflet */\n");
  testing::WriteText(JoinPath(dir, "leaflet.css"), "/* leaflet */\n");
  testing::WriteText(JoinPath(dir, "images/layers.png"), "png");
  testing::WriteText(JoinPath(dir, "copyright"), "BSD-2-Clause\n");
}

class ReplayCli : public ::testing::Test {
 protected:
  void SetUp() override {
    WriteFakeLeaflet(leaflet_.path());
    WriteTrace(trace_.File("X_u2"), std::string(kStepsHeader) + kSteps,
               std::string(kEventsHeader) + kEvents);
  }
  testing::CommandResult Replay(const std::string& trace_dir, const std::string& out = "") {
    return testing::RunTsrl({"replay", "--trace", trace_dir, "--leaflet", leaflet_.path(),
                             "--leaflet-licence", leaflet_.File("copyright"), "--out",
                             out.empty() ? out_.path() : out});
  }
  testing::TempDir leaflet_, trace_, out_;
};

TEST_F(ReplayCli, WritesASelfContainedSiteWithProvenance) {
  auto r = Replay(trace_.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("1 trace(s) x 1 day(s), 6 UAV steps"));
  for (const char* file : {"index.html", "replay.js", "replay.css", "replay-data.js",
                           "leaflet/leaflet.js", "leaflet/leaflet.css", "leaflet/images/layers.png",
                           "leaflet/LICENSE", "config.yaml", "log.txt"})
    EXPECT_TRUE(FileExists(out_.File(file))) << file;
  EXPECT_THAT(testing::ReadText(out_.File("index.html")), HasSubstr("replay-data.js"));
  EXPECT_EQ(testing::ReadText(out_.File("leaflet/LICENSE")), "BSD-2-Clause\n");
  const std::string manifest = testing::ReadText(out_.File("manifest.yaml"));
  EXPECT_THAT(manifest, HasSubstr("status: complete"));
  EXPECT_THAT(manifest, HasSubstr("uav_steps: \"6\""));
  // Without --data the box is the trace's extent and the title names the trace folder.
  const std::string data = testing::ReadText(out_.File("replay-data.js"));
  EXPECT_THAT(data, HasSubstr("\"box_source\":\"trace\""));
  EXPECT_THAT(data, HasSubstr("\"box\":[120.1948,30.3,120.2103,30.3099]"));
}

// The CLI end to end: a trace coordinate of 1e308 would overflow the page's integer offsets
// (docs/replay.md §3), so it is refused before anything is written.
TEST_F(ReplayCli, AnOverflowingCoordinateExitsTwoNamingFileAndLineAndWritesNothing) {
  WriteTrace(trace_.File("X_u2"),
             std::string(kStepsHeader) + Replaced(kSteps, "30.308094", "1e308"),
             std::string(kEventsHeader) + kEvents);
  auto r = Replay(trace_.path());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(trace_.File("X_u2/steps.csv") +
                               ":6: column lat: expected a number in [-90, 90], got '1e308'"));
  EXPECT_FALSE(FileExists(out_.File("index.html")));
  EXPECT_FALSE(FileExists(out_.File("replay-data.js")));
}

// The --data depot becomes the page's origin in integer micro-degrees: one off the globe would
// reach it overflowed. (A trace with a UAV at the depot would be refused as written on another
// city; this one has none.)
TEST_F(ReplayCli, ADataDepotOffTheGlobeExitsTwoNamingMetaYaml) {
  testing::TempDir city;
  testing::MakeSyntheticCity(city.path(), 3);
  const std::string meta = testing::ReadText(city.File("meta.yaml"));
  testing::WriteText(
      city.File("meta.yaml"),
      std::regex_replace(meta, std::regex("depot: \\[[^\\]]*\\]"), "depot: [1e308, 30.3]"));
  std::string steps = std::string(kStepsHeader) + kSteps;
  for (size_t at; (at = steps.find(",IDLE,0.00,")) != std::string::npos;)
    steps.replace(at, 11, ",IDLE,1.00,");
  WriteTrace(trace_.File("X_u2"), steps, std::string(kEventsHeader) + kEvents);
  auto r = testing::RunTsrl({"replay", "--trace", trace_.path(), "--data", city.path(), "--leaflet",
                             leaflet_.path(), "--leaflet-licence", leaflet_.File("copyright"),
                             "--out", out_.path()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(city.File("meta.yaml") + ": depot: (1e+308, 30.3) is not a "
                                                        "longitude in [-180, 180]"));
  EXPECT_FALSE(FileExists(out_.File("replay-data.js")));
}

TEST_F(ReplayCli, BadInputExitsTwoNamingThePathAndChangesNothing) {
  auto no_folder = Replay(trace_.File("absent"));
  EXPECT_EQ(no_folder.exit_code, 2);
  EXPECT_THAT(no_folder.err, HasSubstr("'" + trace_.File("absent") + "' is not a folder"));

  testing::TempDir empty;
  auto no_traces = Replay(empty.path());
  EXPECT_EQ(no_traces.exit_code, 2);
  EXPECT_THAT(no_traces.err, HasSubstr("holds no trace folders"));

  std::filesystem::remove(trace_.File("X_u2/events.csv"));
  auto half = Replay(trace_.path());
  EXPECT_EQ(half.exit_code, 2);
  EXPECT_THAT(half.err, HasSubstr(trace_.File("X_u2/events.csv") + ": missing"));

  std::string steps = kStepsHeader;
  WriteTrace(trace_.File("X_u2"), steps.replace(steps.find(",wind_v_ms"), 10, "") + kSteps,
             kEventsHeader);
  auto column = Replay(trace_.path());
  EXPECT_EQ(column.exit_code, 2);
  EXPECT_THAT(column.err,
              HasSubstr(trace_.File("X_u2/steps.csv") + ":1: missing required column wind_v_ms"));

  auto no_leaflet = testing::RunTsrl(
      {"replay", "--trace", trace_.path(), "--leaflet", empty.path(), "--out", out_.path()});
  EXPECT_EQ(no_leaflet.exit_code, 2);
  EXPECT_THAT(no_leaflet.err, HasSubstr("Leaflet: " + empty.File("leaflet.js") +
                                        " is missing; install Debian's package libjs-leaflet"));
  EXPECT_FALSE(FileExists(out_.File("index.html")));
}

// eval --trace writes a folder's trace.yaml after its two files (docs/formats.md §7.3): replay
// refuses a file cut short, even at a line boundary where every row left reads fine, or edited
// since; a folder without trace.yaml is read with a warning.
TEST_F(ReplayCli, ATraceCutShortOrEditedIsRefusedAndOneWithoutTraceYamlIsReadWithAWarning) {
  testing::TempDir city, eval, trace, site;
  testing::MakeSyntheticCity(city.path(), 3);
  auto e = testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG", "--uavs", "2",
                             "--split", "val", "--trace", trace.path(), "--out", eval.path()});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const std::string folder = trace.File("SFG_u2");
  const std::string events_csv = JoinPath(folder, "events.csv");
  const std::string manifest = testing::ReadText(JoinPath(folder, "trace.yaml"));
  const size_t steps_rows = testing::ReadCsvRows(JoinPath(folder, "steps.csv")).size() - 1;
  const size_t events_rows = testing::ReadCsvRows(events_csv).size() - 1;
  EXPECT_THAT(manifest, HasSubstr("status: complete"));
  EXPECT_THAT(manifest, HasSubstr("episodes: 1\n"));
  EXPECT_THAT(manifest, HasSubstr("steps_rows: " + std::to_string(steps_rows) + "\n"));
  EXPECT_THAT(manifest, HasSubstr("events_rows: " + std::to_string(events_rows) + "\n"));
  EXPECT_THAT(manifest, HasSubstr("events_csv_sha256: " + Sha256OfFile(events_csv)));
  auto whole = Replay(trace.path(), site.path());
  ASSERT_EQ(whole.exit_code, 0) << whole.err;
  EXPECT_THAT(whole.err, Not(HasSubstr("trace.yaml")));

  const std::string text = testing::ReadText(events_csv);
  size_t end = text.size() - 1;  // the last newline
  for (int k = 0; k < 10; ++k) end = text.rfind('\n', end - 1);
  testing::WriteText(events_csv, text.substr(0, end + 1));
  auto cut = Replay(trace.path());
  EXPECT_EQ(cut.exit_code, 2);
  EXPECT_THAT(cut.err,
              HasSubstr(events_csv + ": incomplete trace: " + std::to_string(events_rows - 10) +
                        " rows, but trace.yaml " + "(written with it by tsrl eval --trace) says " +
                        std::to_string(events_rows) + "; the file was cut short"));

  std::string edited = text;
  edited[edited.size() - 2] = edited[edited.size() - 2] == '1' ? '2' : '1';  // a digit of lat
  testing::WriteText(events_csv, edited);
  auto changed = Replay(trace.path());
  EXPECT_EQ(changed.exit_code, 2);
  EXPECT_THAT(changed.err, HasSubstr(events_csv + ": does not match trace.yaml"));
  EXPECT_FALSE(FileExists(out_.File("index.html")));

  testing::WriteText(events_csv, text);
  std::filesystem::remove(JoinPath(folder, "trace.yaml"));
  auto old = Replay(trace.path());
  EXPECT_EQ(old.exit_code, 0) << old.err;
  EXPECT_THAT(old.err, HasSubstr(folder + " has no trace.yaml (written by an older tsrl)"));
}

}  // namespace
}  // namespace tsrl
