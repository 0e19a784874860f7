#pragma once
// `tsrl tune-speed` (docs/methods.md §10): the constant airspeed fraction that maximises J, per
// fleet size, on the validation episodes. Every candidate plays the same (day, seed) episodes,
// so the choice and the intervals reported against v_max are paired. The same comparison gives
// Stage I its starting point (train-low's best-constant init).

#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/config/run_folder.h"
#include "core/data/city.h"
#include "core/eval/episode.h"
#include "core/eval/paired.h"
#include "core/policy/tuned_speed.h"

namespace tsrl {

struct SpeedCandidate {
  double fraction = 0;
  std::vector<double> profits;  // per episode
  PairedDelta vs_max;           // against fraction 1 (v_max), when it is a candidate
};

struct SpeedComparison {
  std::vector<SpeedCandidate> candidates;
  size_t best = 0;  // highest mean J
};

// Flies `dispatcher` with each constant fraction on `episodes` (fleet size from `config`).
SpeedComparison CompareConstantSpeeds(const ScenarioSource& source, const Config& config,
                                      const std::string& dispatcher,
                                      const std::vector<double>& fractions,
                                      const std::vector<EpisodeKey>& episodes, int threads);

struct TuneSpeedOptions {
  std::string data_dir, out_dir;
  std::vector<int> uavs;           // empty = uav.count
  std::string dispatcher = "sfg";  // the dispatcher the speed is tuned under
  std::vector<double> fractions;   // empty = low.train.init_fractions
  DaySplit split = DaySplit::kVal;
  int days = 0;   // first N days of the split; 0 = all
  int seeds = 3;  // episode seeds 0..seeds-1 per day
  int threads = 1;
  Config config;
  RunInfo run;
};

struct TuneSpeedResult {
  TunedSpeeds tuned;
  std::string table;  // the readable summary
};

// Writes DIR/tuned.yaml (what `eval --speed tuned --tuned DIR` reads) and DIR/tuning.csv.
TuneSpeedResult RunTuneSpeed(const TuneSpeedOptions& options);

}  // namespace tsrl
