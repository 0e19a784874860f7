#include "core/infer/smore_model.h"

#include <algorithm>
#include <cmath>

#include "core/infer/choice.h"
#include "core/infer/pair_features.h"
#include "core/infer/weights.h"

namespace tsrl {

namespace {
constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;
}  // namespace

void SmoreLogPrior(const float* gain, const float* cost, const uint8_t* valid, int m,
                   float* log_prior) {
  std::vector<float> score(m, 0.f);
  float lo = 1e30f, hi = -1e30f;
  for (int j = 0; j < m; ++j) {
    if (!valid[j]) continue;
    score[j] = std::min(5.f, std::max(gain[j], 0.f) / (std::max(cost[j], 0.f) + 1e-3f));
    lo = std::min(lo, score[j]);
    hi = std::max(hi, score[j]);
  }
  for (int j = 0; j < m; ++j) {
    if (!valid[j]) {
      log_prior[j] = 0.f;
      continue;
    }
    const float s = hi - lo < 1e-5f ? 1.f : (score[j] - lo) / (hi - lo);
    log_prior[j] = -0.5f / (1e-3f + s * s);
  }
}

SmoreModel SmoreModel::FromWeights(const WeightFile& w, const SmoreInfo& info) {
  SmoreModel s;
  s.info_ = info;
  s.norm_ = ObservationNormalizers::Load(w);
  s.uavs_ = SetEncoder::FromWeights(w, "uav_in", "uav_layer", info.layers, info.heads);
  s.tasks_ = SetEncoder::FromWeights(w, "task_in", "task_layer", info.layers, info.heads);
  s.context_ = Mlp::FromWeights(w, "context", Activation::kNone);
  s.up_attn_ = MultiHeadAttention::FromWeights(w, "up_attn", info.heads);
  s.up_key_ = Mlp::FromWeights(w, "up_key", Activation::kNone);
  s.low_attn_ = MultiHeadAttention::FromWeights(w, "low_attn", info.heads);
  s.low_key_ = Mlp::FromWeights(w, "low_key", Activation::kNone);
  return s;
}

void SmoreModel::Encode(const DispatchObservation& obs) {
  const int n = obs.num_uavs, m = obs.num_tasks, e = info_.embed;
  g_.assign(obs.global.begin(), obs.global.end());
  norm_.global.Normalize(g_.data(), 1);
  tasks_.Forward(obs.task, m, kFz, norm_.task, g_, obs.task_mask.data(), &h_z_);
  uavs_.Forward(obs.uav, n, kFu, norm_.uav, g_, nullptr, &h_u_);
  MaskedMean(h_z_.data(), obs.task_mask.data(), m, e, &zbar_);
  const float* c = context_.Forward(h_u_.data(), n);
  c_.assign(e, 0.f);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < e; ++d) c_[d] += c[size_t(i) * e + d] / n;
}

void SmoreModel::UavLogits(const DispatchObservation& obs) {
  const int n = obs.num_uavs, e = info_.embed;
  in_.assign(c_.begin(), c_.end());
  in_.insert(in_.end(), g_.begin(), g_.end());
  glimpse_.resize(e);
  up_attn_.Forward(in_.data(), 1, h_u_.data(), n, obs.uav_mask.data(), glimpse_.data());
  const float* k = up_key_.Forward(h_u_.data(), n);
  logits_.assign(n, kMaskedLogitF);
  const float scale = 1.0f / std::sqrt(float(e));
  for (int i = 0; i < n; ++i) {
    if (!obs.uav_mask[i]) continue;
    float s = 0;
    for (int d = 0; d < e; ++d) s += glimpse_[d] * k[size_t(i) * e + d];
    logits_[i] = 10.f * std::tanh(s * scale);
  }
}

void SmoreModel::TaskLogits(const DispatchObservation& obs, int w) {
  const int m = obs.num_tasks, e = info_.embed;
  kv_.resize(size_t(m) * (e + 2));
  gain_.resize(m);
  cost_.resize(m);
  valid_.resize(m);
  for (int j = 0; j < m; ++j) {
    gain_[j] = obs.task[size_t(j) * kFz + task_col::kCoverageGain];
    cost_[j] = PairCost(obs, w, j);
    valid_[j] = obs.PairValid(w, j);
    float* row = &kv_[size_t(j) * (e + 2)];
    std::copy_n(&h_z_[size_t(j) * e], e, row);
    row[e] = cost_[j];
    row[e + 1] = gain_[j];
  }
  in_.assign(zbar_.begin(), zbar_.end());
  in_.insert(in_.end(), h_u_.begin() + size_t(w) * e, h_u_.begin() + size_t(w + 1) * e);
  in_.insert(in_.end(), c_.begin(), c_.end());
  glimpse_.resize(e);
  low_attn_.Forward(in_.data(), 1, kv_.data(), m, valid_.data(), glimpse_.data());
  const float* k = low_key_.Forward(kv_.data(), m);
  prior_.resize(m);
  SmoreLogPrior(gain_.data(), cost_.data(), valid_.data(), m, prior_.data());
  logits_.assign(m, kMaskedLogitF);
  const float scale = 1.0f / std::sqrt(float(e));
  for (int j = 0; j < m; ++j) {
    if (!valid_[j]) continue;
    float s = 0;
    for (int d = 0; d < e; ++d) s += glimpse_[d] * k[size_t(j) * e + d];
    logits_[j] = 10.f * std::tanh(s * scale) + prior_[j];
  }
}

MacroAction SmoreModel::Decide(const DispatchObservation& obs, bool greedy, Rng* rng) {
  Encode(obs);
  UavLogits(obs);
  const int w = ChooseIndex(logits_.data(), obs.num_uavs, greedy, rng);
  TaskLogits(obs, w);
  // A valid UAV always has a feasible task; the null action only guards a malformed mask.
  if (std::none_of(valid_.begin(), valid_.end(), [](uint8_t v) { return v != 0; }))
    return {w, MacroAction::kNoTask};
  return {w, ChooseIndex(logits_.data(), obs.num_tasks, greedy, rng)};
}

double SmoreModel::LogProb(const DispatchObservation& obs, MacroAction a) {
  Encode(obs);
  std::vector<double> p;
  UavLogits(obs);
  SoftmaxOf(logits_.data(), obs.num_uavs, &p);
  const double log_uav = std::log(p[a.uav]);
  TaskLogits(obs, a.uav);
  const bool any = std::any_of(valid_.begin(), valid_.end(), [](uint8_t v) { return v != 0; });
  if (a.task == MacroAction::kNoTask) return any ? -INFINITY : log_uav;  // SMORE never holds
  SoftmaxOf(logits_.data(), obs.num_tasks, &p);
  return log_uav + std::log(p[a.task]);
}

MacroAction SmoreModel::Imitate(const DispatchObservation&, MacroAction teacher) {
  return teacher.task == MacroAction::kNoTask ? MacroAction::Stop() : teacher;
}

}  // namespace tsrl
