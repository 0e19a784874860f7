#pragma once
// Checkpoints (SPEC 5): weights, optimiser state, normaliser statistics, step counters and RNG
// state in one torch archive, written to a temporary name and renamed, so `--resume`
// continues a killed run exactly where its last checkpoint left it.

#include <torch/torch.h>

#include <string>

#include "core/infer/normalizer.h"
#include "core/util/rng.h"
#include "learn/flat_adam.h"

namespace tsrl {

class CheckpointWriter {
 public:
  void Module(const std::string& key, torch::nn::Module& module);
  void Optimizer(const std::string& key, FlatAdam& optimizer);
  void Int(const std::string& key, int64_t value);
  void Double(const std::string& key, double value);
  void Normalizer(const std::string& key, const RunningMeanStd& stats);
  void RngState(const std::string& key, const Rng& rng);
  void Save(const std::string& path);

 private:
  torch::serialize::OutputArchive archive_;
};

class CheckpointReader {
 public:
  // Throws UsageError naming the file when it cannot be read.
  explicit CheckpointReader(const std::string& path);
  void Module(const std::string& key, torch::nn::Module& module);
  void Optimizer(const std::string& key, FlatAdam* optimizer);
  int64_t Int(const std::string& key);
  double Double(const std::string& key);
  void Normalizer(const std::string& key, RunningMeanStd* stats);
  void RngState(const std::string& key, Rng* rng);

 private:
  std::string path_;
  torch::serialize::InputArchive archive_;
};

}  // namespace tsrl
