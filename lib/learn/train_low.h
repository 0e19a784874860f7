#pragma once
// `tsrl train-low`: Stage I, the wind-aware velocity controller (docs/methods.md §13).
//
// PPO on the full simulator with a scripted dispatcher (low.train.dispatcher, default SFG)
// producing delivery, sensing and return legs. Every UAV away from the depot is one agent;
// all of them, across low.train.num_envs environments on random train days, act in one batched
// torch-free forward per micro step. A flight ends (terminal) when the UAV lands or runs out of
// battery; the day's end truncates and bootstraps. Model selection on validation days keeps the
// best policy. The run's life cycle is the PPO run of learn/ppo_run.h. Outputs in --out
// (docs/formats.md §8): policy.bin + low.yaml (what `eval --low` and `train-high` read), the
// curves, the checkpoint and the provenance files.

#include <string>

#include "core/config/config.h"
#include "core/config/run_folder.h"
#include "learn/training_result.h"

namespace tsrl {

struct TrainLowOptions {
  std::string data_dir, out_dir;
  bool resume = false;
  Config config;
  RunInfo run;
};

TrainingResult RunTrainLow(const TrainLowOptions& options);

}  // namespace tsrl
