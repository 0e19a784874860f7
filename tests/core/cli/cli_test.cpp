// End-to-end runs of the built `tsrl` binary on small data.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <map>
#include <utility>

#include "core/data/city.h"
#include "core/util/atomic_file.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

using ::testing::HasSubstr;
using testing::RunTsrl;

// A three-day Shanghai city (3 UAVs, 4 sensing tasks) with an untrained TSRL model and velocity
// controller beside it; false when tsrl is built without libtorch.
bool MakeCityWithUntrainedTsrl(const testing::TempDir& city, const testing::TempDir& model,
                               const testing::TempDir& low) {
  testing::MakeSyntheticCity(city.path(), 3, "shanghai", {"uav.count=3", "sensing.count=4"});
  return testing::CopyUntrainedModel("tsrl", model.path()) &&
         testing::CopyUntrainedModel("low", low.path());
}

TEST(Cli, PreprocessSyntheticThenWeatherWritesACityFolder) {
  testing::TempDir tmp;
  auto r = RunTsrl({"preprocess", "--synthetic", "--config", "shanghai", "--set",
                    "city.end_date=2022-08-10", "--out", tmp.path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("Table 1: shanghai (synthetic)"));
  EXPECT_THAT(r.out, HasSubstr("2022/08/01-2022/08/10"));
  auto w = RunTsrl({"fetch-weather", "--synthetic", "--out", tmp.path()});
  ASSERT_EQ(w.exit_code, 0) << w.err;
  EXPECT_THAT(w.out, HasSubstr("240 hours"));  // inherits the city's 10 days from its config.yaml
  City city = LoadCity(tmp.path());
  EXPECT_EQ(city.days.size(), 10u);
  EXPECT_THAT(testing::ReadText(tmp.File("overrides.txt")),
              HasSubstr("--set city.end_date=2022-08-10"));
  EXPECT_THAT(testing::ReadText(tmp.File("config.yaml")), HasSubstr("max_speed_kmh: 36"));
}

TEST(Cli, BadInputExitsTwoNamingTheProblem) {
  testing::TempDir tmp;
  auto missing = RunTsrl({"preprocess", "--lade", testing::FixturePath("lade_missing_column.csv"),
                          "--out", tmp.path()});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("missing required columns accept_gps_lat, delivery_time"));
  auto key = RunTsrl({"preprocess", "--synthetic", "--set", "uav.cuont=3", "--out", tmp.path()});
  EXPECT_EQ(key.exit_code, 2);
  EXPECT_THAT(key.err, HasSubstr("did you mean 'uav.count'"));
  auto both = RunTsrl({"preprocess", "--synthetic", "--lade", "x.csv", "--out", tmp.path()});
  EXPECT_EQ(both.exit_code, 2);
  auto no_out = RunTsrl({"preprocess", "--synthetic"});
  EXPECT_EQ(no_out.exit_code, 2);
  EXPECT_THAT(no_out.err, HasSubstr("--out"));
  auto unknown = RunTsrl({"frobnicate"});
  EXPECT_EQ(unknown.exit_code, 2);
}

TEST(Cli, NetworkFailureExitsOne) {
  testing::TempDir tmp;
  auto r = RunTsrl({"fetch-weather", "--base-url", "http://127.0.0.1:9", "--set",
                    "weather.retries=0", "--set", "city.end_date=2022-05-01", "--out", tmp.path()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("network error"));
}

TEST(Cli, ConfigPrintsTheResolvedYaml) {
  auto r = RunTsrl({"config", "--config", "paper-literal", "--set", "uav.count=30"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("k1: 1e-05"));
  EXPECT_THAT(r.out, HasSubstr("count: 30"));
}

TEST(Cli, RealShanghaiFileReportsWhatItKeptAndRejected) {
  std::string dir = testing::SharedDataDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data not present";
  testing::TempDir tmp;
  auto r = RunTsrl({"preprocess", "--lade", dir + "/lade/delivery_sh_0501-0515_lade17.csv",
                    "--config", testing::SourceDir() + "/experiments/configs/shanghai.yaml",
                    "--set", "city.start_date=2022-05-01", "--set", "city.end_date=2022-05-15",
                    "--set", "data.orders_per_day=0", "--out", tmp.path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("Total Orders         3230"));
  EXPECT_THAT(r.out, HasSubstr("rows read 5457, kept 3230, rejected 0, filtered 2227"));
  EXPECT_THAT(testing::ReadText(tmp.File("preprocess_report.csv")),
              HasSubstr("filtered,outside_bbox,2227,"));
}

TEST(CliEval, LearnedMethodsAreFoundUnderModelsByTheirTrainingName) {
  testing::TempDir city, low, models, out;
  testing::MakeSyntheticCity(city.path(), 3, "shanghai", {"uav.count=3", "sensing.count=4"});
  if (!testing::CopyUntrainedModel("tsrl", models.path() + "/tsrl") ||
      !testing::CopyUntrainedModel("low", low.path()))
    GTEST_SKIP() << "tsrl built without libtorch";
  auto r =
      testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG,TSRL,wo-vs", "--models",
                        models.path(), "--low", low.path(), "--uavs", "3", "--out", out.path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string summary = testing::ReadText(out.File("summary.csv"));
  EXPECT_THAT(summary, HasSubstr(",TSRL,3,"));
  EXPECT_THAT(summary, HasSubstr(",w/o VS,3,"));
  // A learned method without its folder: exit 2, naming where it looked and how to make one.
  auto missing =
      testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "w/o SD", "--models",
                        models.path(), "--low", low.path(), "--uavs", "3", "--out", out.path()});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("looked in " + models.path() + "/wo-sd"));
  EXPECT_THAT(missing.err, HasSubstr("tsrl train-high --method wo-sd"));
}

// Several training runs of a method (runs/<method>/seed-<s>, docs/running.md §14) are one
// method in the tables, each run a row group of its own in results.csv.
TEST(CliEval, TrainingRunsUnderSeedFoldersAreOneMethod) {
  testing::TempDir city, low, models, out, bad;
  testing::MakeSyntheticCity(city.path(), 3, "shanghai", {"uav.count=3", "sensing.count=4"});
  if (!testing::CopyUntrainedModel("low", low.path()))
    GTEST_SKIP() << "tsrl built without libtorch";
  for (const char* seed : {"0", "1"}) {
    auto made = testing::RunTsrl({"init-model", "--method", "deco", "--data", city.path(), "--set",
                                  std::string("high.train.seed=") + seed, "--out",
                                  models.path() + "/deco/seed-" + seed});
    ASSERT_EQ(made.exit_code, 0) << made.err;
  }
  auto r = testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG,DECO", "--models",
                             models.path(), "--low", low.path(), "--uavs", "3", "--seeds", "0,1",
                             "--out", out.path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("by fleet size): DECO 2 runs ("));
  const auto results = testing::ReadCsvRows(out.File("results.csv"));
  std::map<std::string, int> rows_per_seed;  // DECO's rows by train_seed
  for (size_t k = 1; k < results.size(); ++k)
    if (results[k][2] == "DECO")
      ++rows_per_seed[results[k][6]];
    else
      EXPECT_EQ(results[k][6], "") << "SFG is not trained";
  EXPECT_EQ(rows_per_seed, (std::map<std::string, int>{{"0", 2}, {"1", 2}}));  // 1 day x 2 seeds
  const auto summary = testing::ReadCsvRows(out.File("summary.csv"));
  ASSERT_EQ(summary.size(), 3u);  // SFG and DECO, one row each
  const auto& header = summary[0];
  auto column = [&](const std::string& name) {
    return std::find(header.begin(), header.end(), name) - header.begin();
  };
  const auto& deco = summary[1][2] == "DECO" ? summary[1] : summary[2];
  EXPECT_EQ(deco[column("runs")], "2");
  EXPECT_EQ(deco[column("delta_interval")], "two-level-bootstrap");
  EXPECT_NE(deco[column("train_std")], "");
  const auto runs = testing::ReadCsvRows(out.File("runs.csv"));
  ASSERT_EQ(runs.size(), 3u);  // DECO's two runs
  EXPECT_EQ(runs[1][4], "0");
  EXPECT_EQ(runs[2][4], "1");

  // A run trained from scratch (high.train.init=random) is a method of its own beside the
  // cloned runs --models finds.
  auto scratch = testing::RunTsrl({"init-model", "--method", "deco", "--data", city.path(), "--set",
                                   "high.train.init=random", "--out", bad.path() + "/s"});
  ASSERT_EQ(scratch.exit_code, 0) << scratch.err;
  auto both = testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG,DECO", "--models",
                                models.path(), "--model", bad.path() + "/s", "--low", low.path(),
                                "--uavs", "3", "--out", out.path() + "/both"});
  ASSERT_EQ(both.exit_code, 0) << both.err;
  const std::string with_scratch = testing::ReadText(out.path() + "/both/summary.csv");
  EXPECT_THAT(with_scratch, HasSubstr(",DECO (scratch),3,"));
  EXPECT_THAT(with_scratch, HasSubstr(",DECO,3,"));
  EXPECT_THAT(both.out, HasSubstr("one training run of DECO (scratch)"));

  // Runs of one method must be one config apart from the seed, each seed once.
  auto other = testing::RunTsrl({"init-model", "--method", "deco", "--data", city.path(), "--set",
                                 "high.train.seed=2", "--set", "high.embed=32", "--out",
                                 bad.path() + "/deco/seed-2"});
  ASSERT_EQ(other.exit_code, 0) << other.err;
  auto mixed =
      testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "DECO", "--model",
                        models.path() + "/deco/seed-0", "--model", bad.path() + "/deco/seed-2",
                        "--low", low.path(), "--uavs", "3", "--out", out.path() + "/mixed"});
  EXPECT_EQ(mixed.exit_code, 2);
  EXPECT_THAT(mixed.err, HasSubstr("are not training runs of one config (they differ in "
                                   "high.embed)"));
  std::filesystem::copy(models.path() + "/deco/seed-1", bad.path() + "/again",
                        std::filesystem::copy_options::recursive);
  auto twice = testing::RunTsrl({"eval", "--data", city.path(), "--model",
                                 models.path() + "/deco/seed-1", "--model", bad.path() + "/again",
                                 "--low", low.path(), "--uavs", "3", "--out", out.path() + "/x"});
  EXPECT_EQ(twice.exit_code, 2);
  EXPECT_THAT(twice.err, HasSubstr("the same run twice"));
  std::filesystem::create_directories(models.path() + "/deco/seed-x");
  auto named = testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "DECO", "--models",
                                 models.path(), "--low", low.path(), "--uavs", "3", "--out",
                                 out.path() + "/y"});
  EXPECT_EQ(named.exit_code, 2);
  EXPECT_THAT(named.err, HasSubstr("seed-x: a training run folder is seed-<integer>"));
}

// A seed-<s> entry under --models that is not the run of seed s is refused naming it, exit 2:
// before, a link looping to itself gave exit 1 with a raw filesystem error, a dangling link or a
// file was skipped without a word (a run silently missing) and another seed's run was counted.
TEST(CliEval, ASeedEntryThatIsNotThatSeedsRunIsRefusedNamingIt) {
  testing::TempDir city, low, models, out;
  testing::MakeSyntheticCity(city.path(), 3, "shanghai", {"uav.count=3", "sensing.count=4"});
  if (!testing::CopyUntrainedModel("low", low.path()))
    GTEST_SKIP() << "tsrl built without libtorch";
  const std::string deco = models.path() + "/deco";
  for (const char* seed : {"0", "1"}) {
    auto made =
        testing::RunTsrl({"init-model", "--method", "deco", "--data", city.path(), "--set",
                          std::string("high.train.seed=") + seed, "--out", deco + "/seed-" + seed});
    ASSERT_EQ(made.exit_code, 0) << made.err;
  }
  auto eval = [&] {
    return testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG,DECO", "--models",
                             models.path(), "--low", low.path(), "--uavs", "3", "--out",
                             out.path()});
  };
  namespace fs = std::filesystem;
  const std::string entry = deco + "/seed-2";
  const std::vector<std::pair<std::function<void()>, std::string>> cases = {
      {[&] { fs::create_symlink("seed-2", entry); }, entry + " cannot be read (Too many levels"},
      {[&] { fs::create_symlink("nowhere", entry); }, entry + " is a symbolic link to nothing"},
      {[&] { testing::WriteText(entry, "notes\n"); }, entry + " is not a folder"},
      {[&] { fs::rename(deco + "/seed-1", entry); },
       entry + " holds the run of high.train.seed 1 (its config.yaml), not 2"},
  };
  for (const auto& [make, message] : cases) {
    make();
    auto r = eval();
    EXPECT_EQ(r.exit_code, 2) << message << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(message));
    if (!fs::exists(deco + "/seed-1")) fs::rename(entry, deco + "/seed-1");
    fs::remove_all(entry);
  }
  // An incomplete run --models found is named as --models's, not as a --model.
  std::string manifest = testing::ReadText(deco + "/seed-1/manifest.yaml");
  manifest.replace(manifest.find("status: complete"), 16, "status: failed");
  testing::WriteText(deco + "/seed-1/manifest.yaml", manifest);
  auto incomplete = eval();
  EXPECT_EQ(incomplete.exit_code, 2);
  const std::string run = "'" + deco + "/seed-1'";
  EXPECT_THAT(incomplete.err,
              HasSubstr(run + " (--models) holds a run that did not complete (status: failed)"));
}

}  // namespace
}  // namespace tsrl

namespace tsrl {
namespace {

TEST(CliEval, EvaluatesTwoDaysAndPrintsTheTable) {
  testing::TempDir city, out, trace;
  testing::MakeSyntheticCity(city.path(), 3, "shanghai");  // 1 train, 1 val, 1 test day
  auto r = testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "random,SFG", "--split",
                             "val", "--uavs", "20", "--seeds", "0,1", "--out", out.path(),
                             "--trace", trace.path(), "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, ::testing::HasSubstr("shanghai (synthetic)"));
  EXPECT_THAT(r.out, ::testing::HasSubstr("SFG"));
  EXPECT_EQ(testing::ReadCsvRows(out.File("results.csv")).size(), 1u + 2 * 2);
  EXPECT_TRUE(FileExists(trace.File("Random_u20/events.csv")));
  EXPECT_TRUE(FileExists(trace.File("SFG_u20/steps.csv")));
  // The city's preset (Shanghai: 36 km/h) carries over from the city folder.
  EXPECT_THAT(testing::ReadText(out.File("config.yaml")),
              ::testing::HasSubstr("max_speed_kmh: 36"));

  auto bad = testing::RunTsrl(
      {"eval", "--data", city.path(), "--baseline", "SFG", "--uavs", "20,x", "--out", out.path()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, ::testing::HasSubstr("--uavs"));
  auto no_weather =
      testing::RunTsrl({"eval", "--data", out.path(), "--baseline", "SFG", "--out", out.path()});
  EXPECT_EQ(no_weather.exit_code, 2);
}

TEST(CliEval, AblationWithoutVelocitySelectionFliesTheModelsDispatcherAtMaxSpeed) {
  testing::TempDir city, low, model, out;
  if (!MakeCityWithUntrainedTsrl(city, model, low)) GTEST_SKIP() << "tsrl built without libtorch";
  // Without a model the method cannot be built: said before any episode runs.
  auto missing = testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG,wo-vs",
                                   "--uavs", "3", "--out", out.path()});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("method w/o VS needs a trained dispatcher"));
  EXPECT_THAT(missing.err, HasSubstr("tsrl train-high --method tsrl"));
  auto r =
      testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "wo-vs", "--model",
                        model.path(), "--low", low.path(), "--uavs", "3", "--out", out.path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string summary = testing::ReadText(out.File("summary.csv"));
  EXPECT_THAT(summary, HasSubstr(",w/o VS,3,"));
  EXPECT_THAT(summary, HasSubstr(",TSRL,3,"));
}

// A method named twice, in any spelling, or a speed given twice, is one method: its episodes
// are played once, so the paired intervals are not narrowed by duplicated episodes.
TEST(CliEval, AMethodNamedTwiceIsEvaluatedOnce) {
  testing::TempDir city, out;
  testing::MakeSyntheticCity(city.path(), 3, "shanghai", {"data.orders_per_day=60"});
  auto r = testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG,Random,sfg",
                             "--speed", "max,max", "--split", "val", "--uavs", "3", "--seeds",
                             "0,1", "--out", out.path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("--baseline names SFG twice (sfg): evaluated once"));
  int sfg = 0;
  for (const auto& row : testing::ReadCsvRows(out.File("results.csv")))
    sfg += std::count(row.begin(), row.end(), "SFG") > 0;
  EXPECT_EQ(sfg, 2);  // 1 val day x 2 seeds
}

// model.yaml says which method a folder is; one whose label was edited to another method's is
// refused rather than printed under the wrong name.
TEST(CliEval, AModelCardLabelledAsAnotherMethodIsRefused) {
  testing::TempDir city, low, model, out;
  if (!MakeCityWithUntrainedTsrl(city, model, low)) GTEST_SKIP() << "tsrl built without libtorch";
  std::string card = testing::ReadText(model.File("model.yaml"));
  card.replace(card.find("method: \"TSRL\""), 14, "method: \"DECO\"");
  testing::WriteText(model.File("model.yaml"), card);
  auto r = testing::RunTsrl({"eval", "--data", city.path(), "--model", model.path(), "--low",
                             low.path(), "--uavs", "3", "--out", out.path()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("model.yaml is inconsistent: method 'DECO', dispatcher 'tsrl'"));
}

// A model trained in another city runs, with a warning naming both cities.
TEST(CliEval, AModelFromAnotherCityIsFlownWithAWarning) {
  testing::TempDir city, low, model, out;
  if (!MakeCityWithUntrainedTsrl(city, model, low)) GTEST_SKIP() << "tsrl built without libtorch";
  auto r = testing::RunTsrl({"eval", "--data", city.path(), "--model", model.path(), "--low",
                             low.path(), "--uavs", "3", "--split", "val", "--out", out.path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("was trained in hangzhou, not shanghai"));
  EXPECT_THAT(r.err, HasSubstr("the velocity controller " + low.path()));
  // --config hangzhou names the model's city in the config, but --data is still Shanghai's.
  auto configured = testing::RunTsrl({"eval", "--data", city.path(), "--config", "hangzhou",
                                      "--model", model.path(), "--low", low.path(), "--uavs", "3",
                                      "--split", "val", "--out", out.path() + "/configured"});
  ASSERT_EQ(configured.exit_code, 0) << configured.err;
  EXPECT_THAT(configured.err,
              HasSubstr("TSRL (" + model.path() + ") was trained in hangzhou, not shanghai"));
}

// A fleet size or a seed listed twice is one: its episodes are played once, so the summary's
// standard deviation and the paired intervals are not computed over duplicated episodes.
TEST(CliEval, AFleetSizeOrSeedListedTwiceIsEvaluatedOnce) {
  testing::TempDir city, out;
  testing::MakeSyntheticCity(city.path(), 3, "shanghai", {"data.orders_per_day=60"});
  auto r = testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG", "--split", "val",
                             "--uavs", "3,3", "--seeds", "0,00,1", "--out", out.path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = testing::ReadCsvRows(out.File("results.csv"));
  EXPECT_EQ(rows.size(), 3u);  // the header, then 1 val day x 1 fleet size x seeds 0 and 1
}

// eval --trace DIR writes into DIR as --out does into its folder: a folder that belongs to
// another command (a city) or holds a user's files is refused, exit 2, and left as it was.
TEST(CliEval, ATraceFolderOfAnotherCommandOrAUserIsRefused) {
  testing::TempDir city, user, out1, out2;
  testing::MakeSyntheticCity(city.path(), 3, "shanghai", {"data.orders_per_day=60"});
  testing::WriteText(user.File("notes.txt"), "mine\n");
  for (const std::string& trace : {city.path(), user.path()}) {
    const std::string out = trace == city.path() ? out1.path() : out2.path();
    auto r = testing::RunTsrl({"eval", "--data", city.path(), "--baseline", "SFG", "--split", "val",
                               "--uavs", "3", "--trace", trace, "--out", out});
    EXPECT_EQ(r.exit_code, 2) << trace << "\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(trace + "/SFG_u3")) << trace;
  }
}

// A card relabelled consistently to a method with the same weight layout (TSRL as w/o SD) is
// caught by the manifest, which records what the folder was made as.
TEST(CliEval, AModelCardRelabelledToASiblingMethodIsRefused) {
  testing::TempDir city, low, model, out;
  if (!MakeCityWithUntrainedTsrl(city, model, low)) GTEST_SKIP() << "tsrl built without libtorch";
  std::string card = testing::ReadText(model.File("model.yaml"));
  for (const auto& [from, to] :
       {std::pair<std::string, std::string>{"method: \"TSRL\"", "method: \"w/o SD\""},
        {"dispatcher: tsrl", "dispatcher: wo-sd"},
        {"variant: tsrl", "variant: wo-sd"}})
    card.replace(card.find(from), from.size(), to);
  testing::WriteText(model.File("model.yaml"), card);
  auto r = testing::RunTsrl({"eval", "--data", city.path(), "--model", model.path(), "--low",
                             low.path(), "--uavs", "3", "--out", out.path()});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("says the folder was made as 'tsrl'"));
}

// --data must be a city folder: a missing or plain folder is named, not replaced by defaults.
TEST(Cli, DataThatIsNotACityFolderIsRefused) {
  testing::TempDir plain;
  auto missing = testing::RunTsrl({"config", "--data", plain.File("nope")});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("is not a city folder (no config.yaml)"));
  auto empty = testing::RunTsrl({"config", "--data", plain.path()});
  EXPECT_EQ(empty.exit_code, 2);
}

}  // namespace
}  // namespace tsrl
