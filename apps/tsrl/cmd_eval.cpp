// tsrl eval: every method x fleet size x day x seed on a city folder -> results.csv, summary.csv.

#include <cstdio>
#include <memory>

#include "commands.h"
#include "core/eval/eval.h"

namespace tsrl::cli {

void AddEval(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    EvalOptions options;
    std::string baselines, uavs, seeds = "0", split = "test", speeds, days;
  };
  auto s = std::make_shared<State>();
  auto* app =
      root.add_subcommand("eval", "evaluate methods on a city folder -> results.csv, summary.csv");
  EvalOptions& o = s->options;
  app->add_option("--data", o.data_dir, "city folder")->required();
  app->add_option("--model", o.model_dirs,
                  "trained dispatcher folder (its method comes from model.yaml); repeatable");
  app->add_option("--models", o.models_dir,
                  "folder of trained dispatchers, one per train-high --method name: a learned "
                  "method in --baseline (e.g. DECO) flies <DIR>/deco");
  app->add_option("--baseline", s->baselines,
                  "methods, comma-separated (case-insensitive): Random,SFG,DFG,...");
  app->add_option("--low", o.low_dir,
                  "trained velocity controller folder, for methods flying `learned`");
  app->add_option("--tuned", o.tuned_dir,
                  "tune-speed folder, for methods flying `tuned` (the best constant airspeed)");
  app->add_option(
      "--speed", s->speeds,
      "fly every method with these speed controllers instead of its own, comma-separated "
      "(max, learned, tuned, fixed)");
  app->add_option("--uavs", s->uavs, "fleet sizes, e.g. 20,25,30 (default uav.count)");
  app->add_option("--split", s->split, "days to evaluate: test, val or train");
  app->add_option("--days", s->days, "only the first N days of the split");
  app->add_option("--seeds", s->seeds,
                  "episode seeds, e.g. 0,1,2 (sensing tasks and random choices)");
  app->add_option("--trace", o.trace_dir,
                  "also write steps.csv and events.csv per method and fleet size");
  app->add_flag("--sample", o.sample, "learned dispatchers sample instead of taking the argmax");
  app->add_flag("--allow-incomplete", o.allow_incomplete,
                "accept a --model or --low folder whose training did not complete");
  AddCommonOptions(app, &s->common, "output folder");
  app->callback([run, s] {
    *run = [s] {
      StartCommand("eval", s->common);
      EvalOptions& o = s->options;
      o.config = ResolveConfig(s->common, o.data_dir);
      o.baselines = SplitList(s->baselines);
      o.speeds = SplitList(s->speeds);
      for (int64_t n : IntListAs(s->uavs, "--uavs", "uav.count")) o.uavs.push_back(int(n));
      o.seeds.clear();
      for (int64_t v : IntListAs(s->seeds, "--seeds", "data.seed")) o.seeds.push_back(v);
      o.split = ParseSplit(s->split);
      if (!s->days.empty()) o.days = int(ParseIntegerIn(s->days, 0, 100000, "--days"));
      o.out_dir = s->common.out;
      o.threads = s->common.threads;
      o.run = MakeRunInfo("eval", s->common);
      EvalResult r = RunEval(o);
      std::printf("%s", r.table.c_str());
      std::printf("%zu episodes in %.1f s -> %s/results.csv, summary.csv\n", r.results.size(),
                  r.seconds, o.out_dir.c_str());
    };
  });
}

}  // namespace tsrl::cli
