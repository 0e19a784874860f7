#pragma once
// `tsrl train-high`: Stage II, the sensing dispatcher (docs/methods.md §14).
//
// One trainer for every learned dispatcher. `--method` names a descriptor of
// core/policy/learned_methods.h (tsrl, wo-sd, wo-sr, deco, smore, d2sn, dyps): its network is the
// learner learn/learners.h attaches to it (learn/dispatch_learner.h), its torch-free policy
// (core/infer/dispatch_policy.h) plays the rollouts, and its config overrides apply (w/o SR:
// reward.lambda_shape = 0). The run's life cycle (folder, --resume, GAE, validate-and-select,
// checkpoints, curves) is the PPO run of learn/ppo_run.h; this stage gives its own steps. PPO on
// decisions over the frozen Stage I velocity controller: every K micro steps each environment
// with a valid UAV plays the method's decisions for that macro step (one or several; later ones
// follow with discount 1); the last one's reward is dJ + timeout penalty + shaping over the K
// micro steps that follow (macro steps without a decision add their reward to the previous
// transition, discounted). The day's end is terminal (high.train.day_end). Starts from a clone
// of SFG (high.train.init), keeps the best policy by paired validation. Outputs in --out
// (docs/formats.md §8): policy.bin + model.yaml (what `eval` reads), the curves, the checkpoint and
// the provenance files.

#include <string>

#include "core/config/config.h"
#include "core/config/run_folder.h"
#include "learn/training_result.h"

namespace tsrl {

struct TrainHighOptions {
  std::string data_dir, low_dir, out_dir;
  // A learned method by name or label (FindLearnedMethod: "tsrl", "wo-sr" or "w/o SR", ...).
  std::string method = "tsrl";
  bool resume = false;
  bool allow_incomplete = false;  // accept a --low folder whose training did not complete
  // Where a Rollout teacher's labels are shared with other runs (--teacher-memo; "": none).
  std::string teacher_memo;
  Config config;
  RunInfo run;
};

TrainingResult RunTrainHigh(const TrainHighOptions& options);

}  // namespace tsrl
