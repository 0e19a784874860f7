// tsrl tune-speed: the best constant airspeed per fleet size on the validation episodes, the
// `tuned` speed controller every method can fly (eval --speed tuned --tuned DIR).

#include <cstdio>
#include <memory>

#include "commands.h"
#include "core/eval/speed_tuning.h"
#include "core/util/strings.h"

namespace tsrl::cli {

void AddTuneSpeed(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    TuneSpeedOptions options;
    std::string uavs, fractions, days, seeds = "3", split = "val";
  };
  auto s = std::make_shared<State>();
  auto* app = root.add_subcommand(
      "tune-speed", "the constant airspeed with the best J per fleet size -> tuned.yaml");
  TuneSpeedOptions& o = s->options;
  app->add_option("--data", o.data_dir, "city folder")->required();
  app->add_option("--uavs", s->uavs, "fleet sizes, e.g. 20,25,30 (default uav.count)");
  app->add_option("--dispatcher", o.dispatcher, "dispatcher flown while tuning (default sfg)");
  app->add_option("--fractions", s->fractions,
                  "airspeed fractions of v_max to try (default low.train.init_fractions)");
  app->add_option("--split", s->split, "days to tune on: val (default), train or test");
  app->add_option("--days", s->days, "only the first N days of the split");
  app->add_option("--seeds", s->seeds, "episode seeds per day (default 3)");
  AddCommonOptions(app, &s->common, "output folder (tuned.yaml, tuning.csv)");
  app->callback([run, s] {
    *run = [s] {
      StartCommand("tune-speed", s->common);
      TuneSpeedOptions& o = s->options;
      o.config = ResolveConfig(s->common, o.data_dir);
      for (int64_t n : IntListAs(s->uavs, "--uavs", "uav.count")) o.uavs.push_back(int(n));
      for (const auto& f : SplitList(s->fractions)) {
        auto v = ParseDouble(f);
        if (!v || *v <= 0 || *v > 1)
          throw UsageError("--fractions: '" + f + "' is not a number in (0, 1]");
        o.fractions.push_back(*v);
      }
      o.split = ParseSplit(s->split);
      if (!s->days.empty()) o.days = int(ParseIntegerIn(s->days, 0, 100000, "--days"));
      o.seeds = int(ParseIntegerIn(s->seeds, 1, 1000, "--seeds"));
      o.out_dir = s->common.out;
      o.threads = s->common.threads;
      o.run = MakeRunInfo("tune-speed", s->common);
      TuneSpeedResult r = RunTuneSpeed(o);
      std::printf("%s-> %s/tuned.yaml, tuning.csv\n", r.table.c_str(), o.out_dir.c_str());
    };
  });
}

}  // namespace tsrl::cli
