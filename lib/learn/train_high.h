#pragma once
// `tsrl train-high`: Stage II, the sensing dispatcher (docs/methods.md §14).
//
// One trainer for every learned dispatcher (`--method`: tsrl, wo-sd, wo-sr = tsrl without the
// shaping reward, deco, d2sn, smore), each method's network behind learn/dispatch_learner.h and
// its inference behind core/infer/dispatch_policy.h. PPO on decisions over the frozen Stage I
// velocity controller: every K micro steps each environment with a valid UAV plays the
// method's decisions for that macro step (one or several; later ones follow with discount 1);
// the last one's reward is dJ + timeout penalty + shaping over the K micro steps that follow
// (macro steps without a decision add their reward to the previous transition, discounted).
// The day's end is terminal (high.train.day_end). Starts from a clone of SFG, keeps the best
// policy by paired validation. Outputs in --out: policy.bin + model.yaml (what `eval` reads),
// curve.csv, val.csv, checkpoint.pt.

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
