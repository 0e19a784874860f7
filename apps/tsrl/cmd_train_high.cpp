// tsrl train-high: Stage II, the sensing dispatcher (PPO) over a frozen Stage I controller.

#include <cstdio>
#include <memory>

#include "commands.h"
#include "core/policy/learned_methods.h"
#include "core/util/error.h"
#include "core/util/log.h"
#include "core/util/strings.h"
#include "learn/train_high.h"
#include "training_flags.h"

namespace tsrl::cli {

void AddTrainHigh(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    TrainHighOptions options;
    TrainingFlags flags;
    std::string variant;
    bool method_given = false;
  };
  auto s = std::make_shared<State>();
  auto* app = root.add_subcommand(
      "train-high", "Stage II: train the sensing dispatcher (PPO) over a frozen Stage I");
  TrainHighOptions& o = s->options;
  app->add_option("--data", o.data_dir, "city folder")->required();
  app->add_option("--low", o.low_dir, "the frozen velocity controller (a train-low folder)")
      ->required();
  auto* method =
      app->add_option("--method", o.method,
                      "the learned dispatcher to train: " + Join(LearnedMethodNames(), ", ") +
                          " (wo-sd: single-stage ablation, wo-sr: TSRL without shaping)");
  app->add_option("--variant", s->variant, "deprecated alias of --method");
  app->add_flag("--allow-incomplete", o.allow_incomplete,
                "accept a --low folder whose training did not complete");
  app->add_option("--teacher-memo", o.teacher_memo,
                  "a folder where the Rollout teacher's labels are kept and shared with other "
                  "runs (high.train.teacher = rollout)");
  s->flags.Add(app, "high", "dispatcher decisions", &o.resume);
  AddCommonOptions(app, &s->common,
                   "output folder (policy.bin, model.yaml, curve.csv, checkpoint.pt)");
  app->callback([run, s, method] {
    s->method_given = method->count() > 0;
    *run = [s] {
      if (!s->variant.empty()) {
        log::Warn("--variant is deprecated: use --method {}", s->variant);
        if (s->method_given &&
            FindLearnedMethod(s->variant).name != FindLearnedMethod(s->options.method).name)
          throw UsageError("--method " + s->options.method + " and --variant " + s->variant +
                           " name different methods; give --method only");
        s->options.method = s->variant;
      }
      PrepareTraining("train-high", "high", s->common, s->flags, &s->options);
      std::printf("%s", RunTrainHigh(s->options).summary.c_str());
    };
  });
}

}  // namespace tsrl::cli
