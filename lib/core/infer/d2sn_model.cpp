#include "core/infer/d2sn_model.h"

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

D2snModel D2snModel::FromWeights(const WeightFile& w, const D2snInfo& info) {
  D2snModel d;
  d.info_ = info;
  d.norm_ = ObservationNormalizers::Load(w);
  d.uavs_ = SetEncoder::FromWeights(w, "uav_in", "uav_layer", info.layers, info.heads);
  d.tasks_ = SetEncoder::FromWeights(w, "task_in", "task_layer", info.layers, info.heads);
  d.cross_uz_ = MultiHeadAttention::FromWeights(w, "cross_uz", info.heads);
  d.cross_zu_ = MultiHeadAttention::FromWeights(w, "cross_zu", info.heads);
  LoadLayerNorm(w, "cross_u_norm", info.embed, &d.cross_u_gamma_, &d.cross_u_beta_);
  LoadLayerNorm(w, "cross_z_norm", info.embed, &d.cross_z_gamma_, &d.cross_z_beta_);
  d.pair_q_ = Mlp::FromWeights(w, "pair_q", Activation::kNone);
  d.pair_k_ = Mlp::FromWeights(w, "pair_k", Activation::kNone);
  d.hold_ = Mlp::FromWeights(w, "hold", Activation::kRelu);
  d.cost_weight_ = w.Get("pair_cost_weight", {1}).data[0];
  return d;
}

void D2snModel::Logits(const DispatchObservation& obs) {
  const int n = obs.num_uavs, m = obs.num_tasks, e = info_.embed;
  g_.assign(obs.global.begin(), obs.global.end());
  norm_.global.Normalize(g_.data(), 1);
  uavs_.Forward(obs.uav, n, kFu, norm_.uav, g_, nullptr, &h_u_);
  tasks_.Forward(obs.task, m, kFz, norm_.task, g_, obs.task_mask.data(), &h_z_);
  // Cross-attention both ways, from the self-attended sets.
  std::vector<float> u2(h_u_.size()), z2(h_z_.size());
  cross_uz_.Forward(h_u_.data(), n, h_z_.data(), m, obs.task_mask.data(), u2.data());
  cross_zu_.Forward(h_z_.data(), m, h_u_.data(), n, nullptr, z2.data());
  for (size_t k = 0; k < u2.size(); ++k) u2[k] += h_u_[k];
  for (size_t k = 0; k < z2.size(); ++k) z2[k] += h_z_[k];
  LayerNormForward(cross_u_gamma_.data(), cross_u_beta_.data(), e, u2.data(), n);
  LayerNormForward(cross_z_gamma_.data(), cross_z_beta_.data(), e, z2.data(), m);

  const float* q = pair_q_.Forward(u2.data(), n);
  q_.assign(q, q + size_t(n) * e);
  const float* k = pair_k_.Forward(z2.data(), m);
  k_.assign(k, k + size_t(m) * e);
  logits_.assign(size_t(n) * m + 1, kMaskedLogitF);
  const float scale = 1.0f / std::sqrt(float(e));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      if (!obs.PairValid(i, j)) continue;
      float s = 0;
      for (int d = 0; d < e; ++d) s += q_[size_t(i) * e + d] * k_[size_t(j) * e + d];
      const float cost = PairCost(obs, i, j);
      logits_[size_t(i) * m + j] = 10.f * std::tanh(s * scale + cost_weight_ * cost);
    }
  // HOLD from the pooled sets and the global row.
  std::vector<uint8_t> all(n, 1);
  MaskedMean(u2.data(), all.data(), n, e, &pooled_);
  MaskedMean(z2.data(), obs.task_mask.data(), m, e, &zbar_);
  pooled_.insert(pooled_.end(), zbar_.begin(), zbar_.end());
  pooled_.insert(pooled_.end(), g_.begin(), g_.end());
  logits_[size_t(n) * m] = hold_.Forward(pooled_.data(), 1)[0];
}

MacroAction D2snModel::Hold(const DispatchObservation& obs) {
  for (int i = 0; i < obs.num_uavs; ++i)
    if (obs.uav_mask[i]) return {i, MacroAction::kNoTask};
  return MacroAction::Stop();
}

MacroAction D2snModel::Decide(const DispatchObservation& obs, bool greedy, Rng* rng) {
  Logits(obs);
  const int m = obs.num_tasks;
  const int pick = ChooseIndex(logits_.data(), static_cast<int>(logits_.size()), greedy, rng);
  held_ = pick == obs.num_uavs * m;
  return held_ ? Hold(obs) : MacroAction{pick / m, pick % m};
}

double D2snModel::LogProb(const DispatchObservation& obs, MacroAction a) {
  Logits(obs);
  std::vector<double> p;
  SoftmaxOf(logits_.data(), static_cast<int>(logits_.size()), &p);
  const size_t index = a.task == MacroAction::kNoTask ? size_t(obs.num_uavs) * obs.num_tasks
                                                      : size_t(a.uav) * obs.num_tasks + a.task;
  return std::log(p[index]);
}

MacroAction D2snModel::Imitate(const DispatchObservation& obs, MacroAction teacher) {
  const bool first = obs.decision == 0 && teacher.task != MacroAction::kNoTask;
  held_ = !first;
  return first ? teacher : Hold(obs);
}

}  // namespace tsrl
