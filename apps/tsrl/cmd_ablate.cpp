// tsrl ablate: TSRL, w/o SD, w/o SR and w/o VS on the same test episodes -> ablation.csv and
// runtime.csv (the paper's ablation figure and Table 3), as a sweep over the variants.

#include <cstdio>
#include <filesystem>
#include <memory>

#include "commands.h"
#include "core/data/city.h"
#include "core/sweep/ablation.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/strings.h"
#include "sweep_driver.h"

namespace tsrl::cli {

void AddAblate(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    AblationSetup setup;
    SweepDriveFlags flags;
  };
  auto s = std::make_shared<State>();
  auto* app = root.add_subcommand(
      "ablate", "TSRL and its ablations on the same episodes -> ablation.csv, runtime.csv");
  AblationSetup& a = s->setup;
  app->add_option("--data", a.data, "city folder")->required();
  app->add_option("--low", a.low, "the velocity controller every variant flies (train-low)")
      ->required();
  app->add_option("--model", a.model, "reuse this trained TSRL dispatcher instead of training one");
  app->add_option("--uavs", a.uavs, "fleet sizes (default 20,25,30)");
  app->add_option("--seeds", a.seeds, "episode seeds (default 0,1,2)");
  app->add_option("--train-seeds", a.train_seeds,
                  "train every variant once per training seed (e.g. 0,1,2); --model then holds "
                  "seed-<s> runs");
  app->add_option("--split", a.split, "days to evaluate: test (default), val or train");
  AddSweepDriveFlags(app, &s->flags);
  AddCommonOptions(app, &s->common, "study folder");
  app->get_option("--out")->required();
  app->callback([run, s] {
    *run = [s] {
      StartCommand("ablate", s->common);
      AblationSetup setup = s->setup;
      IntListAs(setup.uavs, "--uavs", "uav.count");
      IntListAs(setup.seeds, "--seeds", "data.seed");
      if (!setup.train_seeds.empty()) {  // as the cells' folders are named: seed-1, not 01
        std::vector<std::string> seeds;
        for (int64_t seed : IntListAs(setup.train_seeds, "--train-seeds", "high.train.seed"))
          seeds.push_back(std::to_string(seed));  // each once (IntListAs warns of a repeat)
        setup.train_seeds = Join(seeds, ",");
      }
      ParseSplit(setup.split);
      setup.data = AbsolutePath(setup.data);
      setup.low = AbsolutePath(setup.low);
      setup.model = AbsolutePath(setup.model);
      setup.out_dir = AbsolutePath(s->common.out);
      if (!FileExists(JoinPath(setup.data, "meta.yaml")))
        throw UsageError("--data " + setup.data + ": not a city folder (no meta.yaml)");
      if (!FileExists(JoinPath(setup.low, "low.yaml")))
        throw UsageError("--low " + setup.low + ": not a train-low folder (no low.yaml)");
      for (const auto& c : s->common.configs)
        setup.configs.push_back(FileExists(c) ? AbsolutePath(c) : c);
      setup.sets = s->common.sets;
      const std::string spec = WriteAblationSpec(setup);
      CommonOptions common = s->common;
      common.configs.clear();  // they are in the study's spec
      common.sets.clear();
      const SweepOptions o = MakeSweepOptions(LoadSweepSpec(spec), common, "ablate");
      DriveSweep(s->flags, o, [&o] {
        AblationTables t = WriteAblationTables(o);
        std::printf("%s-> %s, %s\n", t.table.c_str(), t.ablation_csv.c_str(),
                    t.runtime_csv.c_str());
      });
    };
  });
}

}  // namespace tsrl::cli
