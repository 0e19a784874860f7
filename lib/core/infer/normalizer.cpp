#include "core/infer/normalizer.h"

#include <algorithm>
#include <cmath>

#include "core/infer/weights.h"

namespace tsrl {

RunningMeanStd::RunningMeanStd(int dims, double epsilon_count)
    : mean_(dims, 0.0),
      var_(dims, 1.0),
      count_(epsilon_count),
      batch_mean_(dims),
      batch_var_(dims) {}

void RunningMeanStd::Set(std::vector<double> mean, std::vector<double> var, double count) {
  mean_ = std::move(mean);
  var_ = std::move(var);
  count_ = count;
  batch_mean_.resize(mean_.size());
  batch_var_.resize(mean_.size());
}

void RunningMeanStd::Update(const float* x, int rows) {
  if (rows <= 0) return;
  const int d = dims();
  std::fill(batch_mean_.begin(), batch_mean_.end(), 0.0);
  std::fill(batch_var_.begin(), batch_var_.end(), 0.0);
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < d; ++k) batch_mean_[k] += x[size_t(r) * d + k];
  for (auto& m : batch_mean_) m /= rows;
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < d; ++k) {
      double diff = x[size_t(r) * d + k] - batch_mean_[k];
      batch_var_[k] += diff * diff;
    }
  for (auto& v : batch_var_) v /= rows;
  RunningMeanStd batch(0);
  batch.mean_ = batch_mean_;
  batch.var_ = batch_var_;
  batch.count_ = rows;
  Merge(batch);
}

void RunningMeanStd::Merge(const RunningMeanStd& o) {
  const double total = count_ + o.count_;
  for (int k = 0; k < dims(); ++k) {
    double delta = o.mean_[k] - mean_[k];
    double m2 = var_[k] * count_ + o.var_[k] * o.count_ + delta * delta * count_ * o.count_ / total;
    mean_[k] += delta * o.count_ / total;
    var_[k] = m2 / total;
  }
  count_ = total;
}

void RunningMeanStd::Normalize(float* x, int rows, double clip) const {
  const int d = dims();
  for (int k = 0; k < d; ++k) {
    const double inv = 1.0 / std::sqrt(var_[k] + 1e-8);
    for (int r = 0; r < rows; ++r) {
      float& v = x[size_t(r) * d + k];
      v = static_cast<float>(std::clamp((v - mean_[k]) * inv, -clip, clip));
    }
  }
}

RewardScaler::RewardScaler(int agents, double gamma)
    : gamma_(gamma), returns_(agents, 0.0), stats_(1) {}

float RewardScaler::Scale(int agent, double reward, bool terminal) {
  double& ret = returns_[agent];
  ret = ret * gamma_ + reward;
  float r = static_cast<float>(ret);
  stats_.Update(&r, 1);
  if (terminal) ret = 0;
  return static_cast<float>(reward / scale());
}

double RewardScaler::scale() const { return std::sqrt(stats_.var()[0] + 1e-8); }

void SaveNormalizer(WeightFile* out, const std::string& name, const RunningMeanStd& n) {
  std::vector<float> mean(n.mean().begin(), n.mean().end()), var(n.var().begin(), n.var().end());
  out->Put(name + ".mean", {n.dims()}, mean);
  out->Put(name + ".var", {n.dims()}, var);
  out->Put(name + ".count", {1}, {static_cast<float>(n.count())});
}

RunningMeanStd LoadNormalizer(const WeightFile& w, const std::string& name, int dims) {
  const NamedTensor& mean = w.Get(name + ".mean", {dims});
  const NamedTensor& var = w.Get(name + ".var", {dims});
  RunningMeanStd n(dims);
  n.Set(std::vector<double>(mean.data.begin(), mean.data.end()),
        std::vector<double>(var.data.begin(), var.data.end()), w.Get(name + ".count", {1}).data[0]);
  return n;
}

}  // namespace tsrl
