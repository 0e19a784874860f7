#pragma once
// Running mean and variance (Chan et al.'s parallel update), the observation normaliser of PPO;
// its statistics are saved with the weights and frozen at evaluation.

#include <cstdint>
#include <string>
#include <vector>

namespace tsrl {

class WeightFile;

class RunningMeanStd {
 public:
  explicit RunningMeanStd(int dims = 0, double epsilon_count = 1e-4);
  int dims() const { return static_cast<int>(mean_.size()); }
  // Folds in a batch of rows x dims() values.
  void Update(const float* batch, int rows);
  // Merges another accumulator (same dims) as if its samples had been seen here.
  void Merge(const RunningMeanStd& other);
  // (x - mean) / sqrt(var + eps), clipped to [-clip, clip], in place.
  void Normalize(float* rows_x_dims, int rows, double clip = 10.0) const;

  const std::vector<double>& mean() const { return mean_; }
  const std::vector<double>& var() const { return var_; }
  double count() const { return count_; }
  void Set(std::vector<double> mean, std::vector<double> var, double count);

 private:
  std::vector<double> mean_, var_;
  double count_;
  std::vector<double> batch_mean_, batch_var_;
};

// The frozen statistics inside an exported weight file: "<name>.mean", ".var" and ".count".
void SaveNormalizer(WeightFile* out, const std::string& name, const RunningMeanStd& n);
RunningMeanStd LoadNormalizer(const WeightFile& weights, const std::string& name, int dims);

// Return-based reward scaling: rewards are divided by the running std of each agent's
// discounted return (as in CleanRL's NormalizeReward).
class RewardScaler {
 public:
  RewardScaler(int agents = 0, double gamma = 0.99);
  // Scales `reward` of `agent`; `terminal` resets that agent's return afterwards.
  float Scale(int agent, double reward, bool terminal);
  double scale() const;
  RunningMeanStd& stats() { return stats_; }
  const RunningMeanStd& stats() const { return stats_; }
  void Resize(int agents) { returns_.assign(agents, 0.0); }
  // Each agent's running discounted return, for checkpoints.
  const std::vector<double>& returns() const { return returns_; }
  void set_returns(std::vector<double> r) { returns_ = std::move(r); }

 private:
  double gamma_;
  std::vector<double> returns_;
  RunningMeanStd stats_;
};

}  // namespace tsrl
