#pragma once
// `tsrl train-low`: Stage I, the wind-aware velocity controller (SPEC 4-5).
//
// PPO on the full simulator with a scripted dispatcher (low.train.dispatcher, default SFG)
// producing delivery, sensing and return legs. Every UAV away from the depot is one agent;
// all of them, across low.train.num_envs environments on random train days, act in one batched
// torch-free forward per micro step. A flight ends (terminal) when the UAV lands or runs out of
// battery; the day's end truncates and bootstraps. Model selection on validation days keeps the
// best policy. Outputs in --out: policy.bin + low.yaml (what `eval --low` and `train-high` read),
// curve.csv, val.csv, checkpoint.pt, and the provenance files.

#include <string>

#include "core/config/config.h"
#include "core/config/run_folder.h"

namespace tsrl {

struct TrainLowOptions {
  std::string data_dir, out_dir;
  bool resume = false;
  Config config;
  RunInfo run;
};

struct TrainLowResult {
  int64_t steps = 0;
  int updates = 0;
  double seconds = 0, samples_per_s = 0;
  double best_val_score = 0;
  int best_update = -1;
  std::string summary;  // a few lines for stdout
};

TrainLowResult RunTrainLow(const TrainLowOptions& options);

// curve.csv columns.
inline constexpr const char* kLowCurveColumns[] = {
    "step",     "episode_return", "policy_loss",   "value_loss", "entropy", "approx_kl",
    "clipfrac", "explained_var",  "energy_per_km", "late_rate",  "sps"};

}  // namespace tsrl
