#pragma once
// What `train-low` and `train-high` report when they finish. Torch-free, so that the CLI and
// anything else that only starts a training run need no torch headers.

#include <cstdint>
#include <string>

namespace tsrl {

struct TrainingResult {
  int64_t steps = 0;  // samples trained on (UAV transitions or decisions), resumed ones included
  int updates = 0;
  double seconds = 0;         // wall time of this invocation
  double samples_per_s = 0;   // samples of this invocation per second
  double best_val_score = 0;  // model-selection score of the kept policy.bin
  int best_update = -1;
  std::string summary;  // a few lines for stdout
};

}  // namespace tsrl
