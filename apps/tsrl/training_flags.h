#pragma once
// --steps, --seed and --resume, shared by train-low and train-high.

#include <string>

#include "cli_common.h"
#include "learn/torch_runtime.h"

namespace tsrl::cli {

struct TrainingFlags {
  std::string steps, seed;
  // `stage` is "low" or "high"; `what` names the steps ("UAV transitions").
  void Add(CLI::App* app, const std::string& stage, const char* what, bool* resume) {
    app->add_option("--steps", steps,
                    std::string(what) + " to train on (" + stage + ".train.total_steps)");
    app->add_option("--seed", seed, "training seed (" + stage + ".train.seed)");
    app->add_flag("--resume", *resume, "continue the checkpoint in --out");
  }
  // The flags as --set overrides after the user's own, so they are checked like the config.
  CommonOptions Resolve(const CommonOptions& common, const std::string& stage) const {
    CommonOptions resolved = common;
    if (!steps.empty()) resolved.sets.push_back(stage + ".train.total_steps=" + steps);
    if (!seed.empty()) resolved.sets.push_back(stage + ".train.seed=" + seed);
    return resolved;
  }
};

// The common start of train-low and train-high: logging, the flags as --sets, the config over
// the city folder's, the provenance and libtorch's threads, into `options`.
template <class Options>
void PrepareTraining(const std::string& command, const std::string& stage,
                     const CommonOptions& common, const TrainingFlags& flags, Options* options) {
  StartCommand(command, common);
  CommonOptions resolved = flags.Resolve(common, stage);
  options->config = ResolveConfig(resolved, options->data_dir);
  options->out_dir = common.out;
  options->run = MakeRunInfo(command, resolved);
  InitTorchRuntime(common.threads);
}

}  // namespace tsrl::cli
