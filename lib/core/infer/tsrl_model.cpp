#include "core/infer/tsrl_model.h"

#include <algorithm>
#include <cmath>

#include "core/infer/choice.h"
#include "core/infer/weights.h"
#include "core/util/error.h"

namespace tsrl {

namespace {

constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;
constexpr float kMasked = kMaskedLogitF;

inline void Relu(float* x, size_t n) {
  for (size_t k = 0; k < n; ++k) x[k] = x[k] > 0 ? x[k] : 0;
}

}  // namespace

TsrlModel TsrlModel::FromWeights(const WeightFile& w, const TsrlModelInfo& info) {
  TsrlModel m;
  m.info_ = info;
  m.norm_ = ObservationNormalizers::Load(w);
  m.uav_enc_ = Mlp::FromWeights(w, "uav_enc", Activation::kRelu);
  m.task_enc_ = Mlp::FromWeights(w, "task_enc", Activation::kRelu);
  m.attn_q_ = Mlp::FromWeights(w, "attn_q", Activation::kNone);
  m.attn_k_ = Mlp::FromWeights(w, "attn_k", Activation::kNone);
  m.attn_v_ = Mlp::FromWeights(w, "attn_v", Activation::kNone);
  m.attn_o_ = Mlp::FromWeights(w, "attn_o", Activation::kNone);
  m.fuse_ = Mlp::FromWeights(w, "fuse", Activation::kNone);
  m.uav_head_ = Mlp::FromWeights(w, "uav_head", Activation::kRelu);
  m.task_head_ = Mlp::FromWeights(w, "task_head", Activation::kRelu);
  m.critic_ = Mlp::FromWeights(w, "critic", Activation::kRelu);
  m.null_key_ = w.Get("null_key", {info.embed}).data;
  m.attn_cost_ = w.Get("attn_cost", {info.heads}).data;
  const int e = info.embed;
  if (m.uav_enc_.in() != kFu + kFg || m.uav_enc_.out() != e || m.task_enc_.in() != kFz + kFg ||
      m.task_enc_.out() != e || m.fuse_.in() != 2 * e || m.uav_head_.in() != 2 * e + kFg + 2 ||
      m.task_head_.in() != 3 * e + 1 || m.critic_.in() != 2 * e + kFg || e % info.heads != 0)
    throw UsageError("dispatcher weights do not match this tsrl's observation (" +
                     std::to_string(kFu) + " UAV, " + std::to_string(kFz) + " task, " +
                     std::to_string(kFg) + " global features)");
  return m;
}

void TsrlModel::Encode(const DispatchObservation& obs, bool all_uavs) {
  const int n = obs.num_uavs, m = obs.num_tasks, e = info_.embed, heads = info_.heads,
            dh = e / heads;
  n_ = n;
  m_ = m;
  uavs_.clear();
  slot_.assign(n, -1);
  for (int i = 0; i < n; ++i)
    if (all_uavs || obs.uav_mask[i]) {
      slot_[i] = static_cast<int>(uavs_.size());
      uavs_.push_back(i);
    }
  const int nu = static_cast<int>(uavs_.size());
  g_n_.assign(obs.global.begin(), obs.global.end());
  norm_.global.Normalize(g_n_.data(), 1);

  // Rows [features ; g], normalised, through an encoder.
  auto encode = [&](const std::vector<float>& features, const std::vector<int>& rows, int f,
                    const RunningMeanStd& norm, Mlp& mlp, std::vector<float>* out) {
    const int count = static_cast<int>(rows.size());
    in_.resize(size_t(count) * (f + kFg));
    for (int r = 0; r < count; ++r) {
      float* dst = &in_[size_t(r) * (f + kFg)];
      std::copy(features.begin() + size_t(rows[r]) * f, features.begin() + size_t(rows[r] + 1) * f,
                dst);
      norm.Normalize(dst, 1);
      std::copy(g_n_.begin(), g_n_.end(), dst + f);
    }
    const float* h = mlp.Forward(in_.data(), count);
    out->assign(h, h + size_t(count) * e);
  };
  encode(obs.uav, uavs_, kFu, norm_.uav, uav_enc_, &h_u_);
  std::vector<int> all_tasks(m);
  for (int j = 0; j < m; ++j) all_tasks[j] = j;
  std::vector<float> h_z;
  encode(obs.task, all_tasks, kFz, norm_.task, task_enc_, &h_z);
  keys_.resize(size_t(m + 1) * e);
  std::copy(null_key_.begin(), null_key_.end(), keys_.begin());
  std::copy(h_z.begin(), h_z.end(), keys_.begin() + e);

  // Cross-attention: each UAV's query over the keys it may take (null always).
  const float* q = attn_q_.Forward(h_u_.data(), nu);
  q_.assign(q, q + size_t(nu) * e);
  const float* k = attn_k_.Forward(keys_.data(), m + 1);
  k_.assign(k, k + size_t(m + 1) * e);
  const float* v = attn_v_.Forward(keys_.data(), m + 1);
  v_.assign(v, v + size_t(m + 1) * e);
  ctx_.assign(size_t(nu) * e, 0.f);
  scores_.resize(m + 1);
  const float scale = 1.0f / std::sqrt(float(dh));
  for (int r = 0; r < nu; ++r) {
    const uint8_t* mask = &obs.pair_mask[size_t(uavs_[r]) * (m + 1)];
    for (int a = 0; a < heads; ++a) {
      const float* qi = &q_[size_t(r) * e + a * dh];
      float hi = -1e30f;
      const float* cost = &obs.added_distance_m[size_t(uavs_[r]) * m];
      for (int key = 0; key <= m; ++key) {
        const float* kk = &k_[size_t(key) * e + a * dh];
        float s = 0;
        for (int d = 0; d < dh; ++d) s += qi[d] * kk[d];
        const float c = key == 0 ? 0.f : static_cast<float>(cost[key - 1] / kPairCostScaleM);
        s = mask[key] ? s * scale + attn_cost_[a] * c : kMasked;
        scores_[key] = s;
        hi = std::max(hi, s);
      }
      float sum = 0;
      for (int key = 0; key <= m; ++key) sum += (scores_[key] = std::exp(scores_[key] - hi));
      float* ci = &ctx_[size_t(r) * e + a * dh];
      for (int key = 0; key <= m; ++key) {
        const float p = scores_[key] / sum;
        const float* vk = &v_[size_t(key) * e + a * dh];
        for (int d = 0; d < dh; ++d) ci[d] += p * vk[d];
      }
    }
  }
  const float* o = attn_o_.Forward(ctx_.data(), nu);
  cat_.resize(size_t(nu) * 2 * e);
  for (int r = 0; r < nu; ++r) {
    std::copy(h_u_.begin() + size_t(r) * e, h_u_.begin() + size_t(r + 1) * e,
              cat_.begin() + size_t(r) * 2 * e);
    std::copy(o + size_t(r) * e, o + size_t(r + 1) * e, cat_.begin() + size_t(r) * 2 * e + e);
  }
  const float* f = fuse_.Forward(cat_.data(), nu);
  f_u_.assign(f, f + size_t(nu) * e);
  Relu(f_u_.data(), f_u_.size());

  // Mean of the active tasks' embeddings.
  p_z_.assign(e, 0.f);
  int active = 0;
  for (int j = 0; j < m; ++j) {
    if (!obs.task_mask[j]) continue;
    ++active;
    for (int d = 0; d < e; ++d) p_z_[d] += keys_[size_t(j + 1) * e + d];
  }
  if (active)
    for (auto& x : p_z_) x /= active;
}

void TsrlModel::TaskLogits(const DispatchObservation& obs, int i, float* out) {
  const int m = obs.num_tasks, e = info_.embed, width = 3 * e + 1;
  head_in_.resize(size_t(m + 1) * width);
  for (int key = 0; key <= m; ++key) {
    float* row = &head_in_[size_t(key) * width];
    const int r = slot_[i];
    std::copy(f_u_.begin() + size_t(r) * e, f_u_.begin() + size_t(r + 1) * e, row);
    std::copy(keys_.begin() + size_t(key) * e, keys_.begin() + size_t(key + 1) * e, row + e);
    std::copy(p_z_.begin(), p_z_.end(), row + 2 * e);
    row[3 * e] =
        key == 0
            ? 0.f
            : static_cast<float>(obs.added_distance_m[size_t(i) * m + key - 1] / kPairCostScaleM);
  }
  const float* logits = task_head_.Forward(head_in_.data(), m + 1);
  const uint8_t* mask = &obs.pair_mask[size_t(i) * (m + 1)];
  for (int key = 0; key <= m; ++key) out[key] = mask[key] ? logits[key] : kMasked;
}

MacroAction TsrlModel::Decide(const DispatchObservation& obs, bool greedy, Rng* rng) {
  Encode(obs, /*all_uavs=*/false);
  const int n = obs.num_uavs, m = obs.num_tasks;
  if (info_.variant == TsrlVariant::kSingleStage) {
    logits_.assign(size_t(n) * (m + 1), kMasked);
    for (int i : uavs_) TaskLogits(obs, i, &logits_[size_t(i) * (m + 1)]);
    int pair = ChooseIndex(logits_.data(), n * (m + 1), greedy, rng);
    int i = pair / (m + 1), key = pair % (m + 1);
    return {i, key == 0 ? MacroAction::kNoTask : key - 1};
  }
  UavLogits(obs);
  int i = ChooseIndex(logits_.data(), n, greedy, rng);
  logits_.resize(std::max(n, m + 1));
  TaskLogits(obs, i, logits_.data());
  int key = ChooseIndex(logits_.data(), m + 1, greedy, rng);
  return {i, key == 0 ? MacroAction::kNoTask : key - 1};
}

void TsrlModel::UavLogits(const DispatchObservation& obs) {
  const int n = obs.num_uavs, e = info_.embed, width = 2 * e + kFg + 2,
            nu = static_cast<int>(uavs_.size());
  head_in_.resize(size_t(nu) * width);
  for (int r = 0; r < nu; ++r) {
    float* row = &head_in_[size_t(r) * width];
    std::copy(f_u_.begin() + size_t(r) * e, f_u_.begin() + size_t(r + 1) * e, row);
    std::copy(p_z_.begin(), p_z_.end(), row + e);
    std::copy(g_n_.begin(), g_n_.end(), row + 2 * e);
    UavTaskSummary(obs, uavs_[r], row + 2 * e + kFg);
  }
  const float* u = uav_head_.Forward(head_in_.data(), nu);
  logits_.assign(n, kMasked);
  for (int r = 0; r < nu; ++r)
    if (obs.uav_mask[uavs_[r]]) logits_[uavs_[r]] = u[r];
}

std::vector<double> TsrlModel::UavProbabilities(const DispatchObservation& obs) {
  Encode(obs, /*all_uavs=*/false);
  UavLogits(obs);
  std::vector<double> p;
  SoftmaxOf(logits_.data(), obs.num_uavs, &p);
  return p;
}

std::vector<double> TsrlModel::TaskProbabilities(const DispatchObservation& obs, int uav) {
  Encode(obs, /*all_uavs=*/false);
  std::vector<float> logits(obs.num_tasks + 1);
  TaskLogits(obs, uav, logits.data());
  std::vector<double> p;
  SoftmaxOf(logits.data(), obs.num_tasks + 1, &p);
  return p;
}

std::vector<double> TsrlModel::PairProbabilities(const DispatchObservation& obs) {
  Encode(obs, /*all_uavs=*/false);
  const int n = obs.num_uavs, m = obs.num_tasks;
  std::vector<float> logits(size_t(n) * (m + 1), kMasked);
  for (int i : uavs_) TaskLogits(obs, i, &logits[size_t(i) * (m + 1)]);
  std::vector<double> p;
  SoftmaxOf(logits.data(), n * (m + 1), &p);
  return p;
}

double TsrlModel::LogProb(const DispatchObservation& obs, MacroAction a) {
  const int key = a.task == MacroAction::kNoTask ? 0 : a.task + 1;
  if (info_.variant == TsrlVariant::kSingleStage)
    return std::log(PairProbabilities(obs)[size_t(a.uav) * (obs.num_tasks + 1) + key]);
  return std::log(UavProbabilities(obs)[a.uav]) + std::log(TaskProbabilities(obs, a.uav)[key]);
}

double TsrlModel::Value(const DispatchObservation& obs) {
  Encode(obs, /*all_uavs=*/true);
  const int n = obs.num_uavs, e = info_.embed;
  std::vector<float> row(2 * e + kFg, 0.f);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < e; ++d) row[d] += f_u_[size_t(i) * e + d] / n;
  std::copy(p_z_.begin(), p_z_.end(), row.begin() + e);
  std::copy(g_n_.begin(), g_n_.end(), row.begin() + 2 * e);
  return critic_.Forward(row.data(), 1)[0];
}

}  // namespace tsrl
