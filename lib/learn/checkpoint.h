#pragma once
// Checkpoints (docs/running.md §5): weights, optimiser state, normaliser statistics, step
// counters, RNG state and the state of every environment in flight, in one torch archive written
// to a temporary name and renamed, so `--resume` continues a killed run exactly where its last
// checkpoint left it.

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
  void Bytes(const std::string& key, const std::string& bytes);
  void Tensor(const std::string& key, const torch::Tensor& tensor);
  // Serialises in memory, then writes atomically: a full disk leaves the previous checkpoint
  // as it was and throws RuntimeError naming the file.
  void Save(const std::string& path);

 private:
  torch::serialize::OutputArchive archive_;
};

class CheckpointReader {
 public:
  // Throws UsageError naming the file when it cannot be read.
  explicit CheckpointReader(const std::string& path);
  // UsageError naming the file when the saved network does not fit `module`.
  void Module(const std::string& key, torch::nn::Module& module);
  void Optimizer(const std::string& key, FlatAdam* optimizer);
  int64_t Int(const std::string& key);
  double Double(const std::string& key);
  void Normalizer(const std::string& key, RunningMeanStd* stats);
  void RngState(const std::string& key, Rng* rng);
  std::string Bytes(const std::string& key);
  torch::Tensor Tensor(const std::string& key);
  bool Has(const std::string& key);

 private:
  // UsageError naming the file and the key when it is missing.
  void Read(const std::string& key, torch::Tensor* out);
  std::string path_;
  torch::serialize::InputArchive archive_;
};

}  // namespace tsrl
