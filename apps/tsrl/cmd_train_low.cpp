// tsrl train-low: Stage I, the wind-aware velocity controller (PPO).

#include <cstdio>
#include <memory>

#include "commands.h"
#include "learn/train_low.h"
#include "training_flags.h"

namespace tsrl::cli {

void AddTrainLow(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    TrainLowOptions options;
    TrainingFlags flags;
  };
  auto s = std::make_shared<State>();
  auto* app =
      root.add_subcommand("train-low", "Stage I: train the wind-aware velocity controller (PPO)");
  app->add_option("--data", s->options.data_dir, "city folder")->required();
  s->flags.Add(app, "low", "UAV transitions", &s->options.resume);
  AddCommonOptions(app, &s->common,
                   "output folder (policy.bin, low.yaml, curve.csv, checkpoint.pt)");
  app->callback([run, s] {
    *run = [s] {
      PrepareTraining("train-low", "low", s->common, s->flags, &s->options);
      std::printf("%s", RunTrainLow(s->options).summary.c_str());
    };
  });
}

}  // namespace tsrl::cli
