#pragma once
// `tsrl train-high`: Stage II, the sensing dispatcher (docs/methods.md §14).
//
// PPO on macro transitions over the frozen Stage I velocity controller: every K micro steps each
// environment with a valid UAV asks the dispatcher for one (UAV, task | null) decision; the
// transition's reward is dJ + timeout penalty + shaping over the K micro steps that follow
// (macro steps without a decision add their reward to the previous transition, discounted). The
// day's end truncates and bootstraps. Variants: tsrl (factorised UAV-then-task), wo-sd (one
// softmax over all pairs), wo-sr (tsrl without the shaping reward), and every other learned
// method by name: one trainer, with each method's network behind learn/dispatch_learner.h and
// its inference behind core/infer/dispatch_policy.h. Outputs in --out:
// policy.bin + model.yaml (what `eval --model` reads), curve.csv, val.csv, checkpoint.pt.

#include <string>

#include "core/config/config.h"
#include "core/config/run_folder.h"
#include "learn/training_result.h"

namespace tsrl {

struct TrainHighOptions {
  std::string data_dir, low_dir, out_dir;
  // A learned method (core/policy/learned_methods.h: tsrl, wo-sd, ...) or wo-sr (TSRL's
  // network without the shaping reward).
  std::string method = "tsrl";
  bool resume = false;
  bool allow_incomplete = false;  // accept a --low folder whose training did not complete
  Config config;
  RunInfo run;
};

TrainingResult RunTrainHigh(const TrainHighOptions& options);

}  // namespace tsrl
