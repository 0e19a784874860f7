#include "core/config/config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <functional>
#include <map>
#include <set>

#include "core/config/presets.h"
#include "core/util/error.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;
using testing::TempDir;
using testing::WriteText;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const UsageError& e) {
    return e.what();
  }
  return "no UsageError";
}

TEST(Config, DefaultsAreTheSpecValues) {
  Config c = LoadConfig({}, {});
  EXPECT_EQ(c.city.name, "hangzhou");
  EXPECT_DOUBLE_EQ(c.city.bbox.lat_min, 30.11);
  EXPECT_DOUBLE_EQ(c.city.bbox.lng_max, 120.37);
  EXPECT_EQ(FormatIsoDate(c.city.start_date), "2022-05-01");
  EXPECT_EQ(FormatIsoDate(c.city.end_date), "2022-07-31");
  EXPECT_FALSE(c.city.depot.has_value());
  EXPECT_EQ(c.data.orders_per_day, 248);
  EXPECT_EQ(c.data.split, (std::array<int, 3>{72, 10, 10}));
  EXPECT_EQ(c.orders.min_window_min, 60);
  EXPECT_EQ(c.orders.max_window_min, 480);
  EXPECT_EQ(c.episode.start_min, 6 * 60);
  EXPECT_EQ(c.episode.end_min, 22 * 60);
  EXPECT_EQ(c.sim.micro_step_min, 5);
  EXPECT_EQ(c.sim.K, 5);
  EXPECT_EQ(c.uav.count, 20);
  EXPECT_EQ(c.uav.battery_kj, 1000);
  EXPECT_EQ(c.uav.reserve_fraction, 0.2);
  EXPECT_EQ(c.uav.max_speed_kmh, 30);
  EXPECT_NEAR(c.uav.charge_kw * 60, 16.67, 0.01);
  EXPECT_EQ(c.uav.ready_fraction, 0.8);
  EXPECT_EQ(c.sensing.count, 20);
  EXPECT_EQ(c.energy.model, EnergyModelKind::kPaper);
  EXPECT_EQ(c.energy.k1, 0.04);
  EXPECT_EQ(c.energy.k2, 4e-6);
  EXPECT_EQ(c.objective.w_z, 2000);
  EXPECT_EQ(c.objective.w_o, 200);
  EXPECT_EQ(c.objective.w_e, 1e-5);
  EXPECT_EQ(c.coverage.grid, (std::array<int, 2>{20, 20}));
  ASSERT_EQ(c.coverage.levels.size(), 3u);
  EXPECT_EQ(c.coverage.levels[2], (std::array<int, 3>{4, 4, 4}));
  EXPECT_EQ(c.coverage.alpha, 0.5);
  EXPECT_EQ(c.reward.timeout_penalty, 200);
  EXPECT_EQ(c.reward.lambda_shape, 2e-4);
  EXPECT_EQ(c.low.plan_speed_fraction, 0.7);
  EXPECT_EQ(c.low.min_speed_fraction, 0.3);
}

// Every preset lists every key (so each is a complete, readable record of the defaults), and the
// presets differ from hangzhou.yaml only where docs/model.md says they do.
TEST(Config, PresetsAreCompleteAndDifferOnlyWhereTheSpecSays) {
  std::set<std::string> schema_keys;
  for (const auto& k : ConfigKeys()) schema_keys.insert(k);
  Config hz = LoadConfig({}, {});
  std::map<std::string, std::set<std::string>> allowed = {
      {"hangzhou", {}},
      {"shanghai",
       {"city.name", "city.bbox", "city.start_date", "city.end_date", "data.orders_per_day",
        "data.avg_od_km", "uav.max_speed_kmh"}},
      {"paper-literal", {"energy.k1", "energy.k2"}},
      // The headroom map's cell (experiments/scripts/contended_preset.py).
      {"hangzhou_contended", {"uav.count", "sensing.count", "weather.synthetic.mean_speed_ms"}},
  };
  for (const auto& preset : EmbeddedPresets()) {
    SCOPED_TRACE(preset.name);
    ASSERT_TRUE(allowed.count(preset.name));
    // Collect the leaf keys of the file.
    std::set<std::string> keys;
    std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n,
                                                                          const std::string& p) {
      for (auto it = n.begin(); it != n.end(); ++it) {
        std::string k = p.empty() ? it->first.Scalar() : p + "." + it->first.Scalar();
        if (schema_keys.count(k))
          keys.insert(k);
        else
          walk(it->second, k);
      }
    };
    walk(YAML::Load(preset.yaml), "");
    EXPECT_EQ(keys, schema_keys);
    Config c = LoadConfig({preset.name}, {});
    for (const auto& key : ConfigKeys()) {
      bool differs = ConfigValueText(c, key) != ConfigValueText(hz, key);
      EXPECT_EQ(differs, allowed[preset.name].count(key) > 0) << key;
    }
  }
  Config sh = LoadConfig({"shanghai"}, {});
  EXPECT_EQ(sh.data.orders_per_day, 225);
  EXPECT_EQ(sh.data.avg_od_km, 17.02);
  EXPECT_EQ(sh.uav.max_speed_kmh, 36);
  EXPECT_DOUBLE_EQ(sh.city.bbox.lat_min, 30.93);
  Config lit = LoadConfig({"paper-literal"}, {});
  EXPECT_EQ(lit.energy.k1, 1e-5);
  EXPECT_EQ(lit.energy.k2, 1e-9);
}

TEST(Config, TheRepositoryPresetFilesAreTheEmbeddedOnes) {
  for (const auto& preset : EmbeddedPresets())
    EXPECT_EQ(
        testing::ReadText(testing::SourceDir() + "/experiments/configs/" + preset.name + ".yaml"),
        preset.yaml);
}

TEST(Config, FilesThenSetsApplyInOrderLaterWins) {
  TempDir tmp;
  WriteText(tmp.File("a.yaml"), "uav:\n  count: 25\nenergy:\n  k1: 0.05\n");
  WriteText(tmp.File("b.yaml"), "uav:\n  count: 30\n");
  Config c = LoadConfig({tmp.File("a.yaml"), tmp.File("b.yaml")},
                        {"energy.k1=0.06", "coverage.levels=[[1,1,1],[2,2,5]]",
                         "city.depot=[120.2, 30.3]", "episode.start=07:00"});
  EXPECT_EQ(c.uav.count, 30);
  EXPECT_EQ(c.energy.k1, 0.06);
  EXPECT_EQ(c.coverage.levels.size(), 2u);
  EXPECT_EQ(c.coverage.levels[1], (std::array<int, 3>{2, 2, 5}));
  ASSERT_TRUE(c.city.depot);
  EXPECT_EQ(c.city.depot->lng, 120.2);
  EXPECT_EQ(c.episode.start_min, 7 * 60);
}

TEST(Config, ResolvedYamlRoundTrips) {
  Config c = LoadConfig({"shanghai"},
                        {"uav.count=25", "city.depot=[121.4, 31.1]", "energy.model=rotary-wing"});
  TempDir tmp;
  WriteText(tmp.File("config.yaml"), ConfigToYaml(c));
  Config back = LoadConfigOver(tmp.File("config.yaml"), {}, {});
  EXPECT_EQ(ConfigToYaml(back), ConfigToYaml(c));
  EXPECT_EQ(back.energy.model, EnergyModelKind::kRotaryWing);
}

TEST(Config, UnknownKeyInAFileNamesFileLineAndSuggests) {
  TempDir tmp;
  WriteText(tmp.File("bad.yaml"), "uav:\n  count: 25\nenergy:\n  k3: 1\n");
  std::string err = ErrorOf([&] { LoadConfig({tmp.File("bad.yaml")}, {}); });
  EXPECT_THAT(err, HasSubstr("bad.yaml:4"));
  EXPECT_THAT(err, HasSubstr("unknown key 'energy.k3'"));
  EXPECT_THAT(err, HasSubstr("did you mean 'energy.k1'"));
  EXPECT_THAT(err, HasSubstr("model, k1, k2, rotary.*"));
}

TEST(Config, UnknownOrSectionKeyInASetIsNamed) {
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"uav.cuont=3"}); }),
              HasSubstr("unknown key 'uav.cuont'; did you mean 'uav.count'?"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"uav=3"}); }), HasSubstr("'uav' is a section"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"uav.count"}); }),
              HasSubstr("expected dotted.key=value"));
}

TEST(Config, WrongTypesAndRangesNameKeyAndAllowedValues) {
  EXPECT_THAT(
      ErrorOf([] { LoadConfig({}, {"uav.count=many"}); }),
      HasSubstr(
          "--set uav.count=many: key 'uav.count': expected an integer in [1, 1000], got 'many'"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"uav.count=2.5"}); }), HasSubstr("expected an integer"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"uav.reserve_fraction=1.5"}); }),
              HasSubstr("expected a number in [0, 0.99], got '1.5'"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"uav.battery_kj=0"}); }), HasSubstr("a number in (0, "));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"energy.model=jet"}); }),
              HasSubstr("expected one of: paper, rotary-wing, got 'jet'"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"city.start_date=2022-13-01"}); }),
              HasSubstr("a date YYYY-MM-DD"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"city.bbox=[1,2,3]"}); }),
              HasSubstr("[lat_min, lat_max, lng_min, lng_max]"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"data.split=[72,10]"}); }),
              HasSubstr("a list of 3 integers"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"episode.end=25:00"}); }),
              HasSubstr("a local time HH:MM"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"uav.count=[1"}); }),
              HasSubstr("not a YAML scalar or flow value"));
}

TEST(Config, WrongTypeInAFileNamesItsLine) {
  TempDir tmp;
  WriteText(tmp.File("c.yaml"), "# comment\nsim:\n  K: five\n");
  EXPECT_THAT(ErrorOf([&] { LoadConfig({tmp.File("c.yaml")}, {}); }),
              HasSubstr("c.yaml:3: key 'sim.K': expected an integer in [1, 1000], got 'five'"));
  WriteText(tmp.File("d.yaml"), "sim: [1, 2]\n");
  EXPECT_THAT(ErrorOf([&] { LoadConfig({tmp.File("d.yaml")}, {}); }),
              HasSubstr("'sim' is a section"));
  WriteText(tmp.File("e.yaml"), "sim:\n  K: [1\n");
  EXPECT_THAT(ErrorOf([&] { LoadConfig({tmp.File("e.yaml")}, {}); }), HasSubstr("invalid YAML"));
}

TEST(Config, RulesAcrossKeysAreChecked) {
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"city.end_date=2022-04-01"}); }),
              HasSubstr("city.end_date"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"episode.end=05:00"}); }), HasSubstr("episode.end"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"coverage.levels=[[1,1,1],[3,3,3]]"}); }),
              HasSubstr("does not divide rows 20"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"coverage.slot_min=50"}); }),
              HasSubstr("coverage.slot_min"));
  EXPECT_THAT(ErrorOf([] { LoadConfig({}, {"orders.min_window_min=500"}); }),
              HasSubstr("orders.min_window_min"));
}

TEST(Config, MissingConfigFileListsThePresets) {
  EXPECT_THAT(ErrorOf([] { LoadConfig({"/nope/x.yaml"}, {}); }),
              HasSubstr("embedded presets: hangzhou, shanghai, paper-literal, hangzhou_contended"));
}

}  // namespace
}  // namespace tsrl
