#pragma once
// `tsrl init-model`: a model folder with freshly initialised weights, exactly as training would
// start them (the same seed streams), for any learned method or the velocity controller. It is
// what `eval` reads, so a pipeline can be run end to end before anything is trained, and what the
// tests fly instead of writing weight names of their own (docs/running.md §12).

#include <string>

#include "core/config/config.h"
#include "core/config/run_folder.h"

namespace tsrl {

struct InitModelOptions {
  std::string method;  // a learned method (core/policy/learned_methods.h) or "low"
  std::string out_dir;
  std::string low_dir;  // recorded in model.yaml as the controller it flies (optional)
  Config config;        // widths and seeds (high.train.seed / low.train.seed)
  RunInfo run;
};

// Writes policy.bin and model.yaml (or low.yaml) with the provenance files; returns a line for
// stdout.
std::string RunInitModel(const InitModelOptions& options);

}  // namespace tsrl
