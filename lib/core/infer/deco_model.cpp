#include "core/infer/deco_model.h"

#include <algorithm>
#include <cmath>

#include "core/infer/choice.h"
#include "core/infer/dispatch_model.h"
#include "core/infer/weights.h"

namespace tsrl {

namespace {

constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;

}  // namespace

DecoModel DecoModel::FromWeights(const WeightFile& w) {
  DecoModel d;
  d.norm_ = ObservationNormalizers::Load(w);
  d.selector_ = Mlp::FromWeights(w, "selector", Activation::kRelu);
  d.scheduler_ = Mlp::FromWeights(w, "scheduler", Activation::kRelu);
  return d;
}

void DecoModel::Normalize(const DispatchObservation& obs) {
  uav_n_.assign(obs.uav.begin(), obs.uav.end());
  norm_.uav.Normalize(uav_n_.data(), obs.num_uavs);
  task_n_.assign(obs.task.begin(), obs.task.end());
  norm_.task.Normalize(task_n_.data(), obs.num_tasks);
  g_n_.assign(obs.global.begin(), obs.global.end());
  norm_.global.Normalize(g_n_.data(), 1);
}

int DecoModel::NextEvent(const DispatchObservation& obs) {
  if (obs.decision == 0) cursor_ = -1;
  int event = -1;
  for (int i = cursor_ + 1; i < obs.num_uavs && event < 0; ++i)
    if (obs.uav_mask[i]) event = i;
  wants_another_ = false;
  for (int i = event + 1; event >= 0 && i < obs.num_uavs && !wants_another_; ++i)
    wants_another_ = obs.uav_mask[i] != 0;
  if (event >= 0) cursor_ = event;
  return event;
}

void DecoModel::SelectorLogits(const DispatchObservation& obs, int i, float out[2]) {
  in_.resize(kFu + kFg + 3);
  std::copy_n(&uav_n_[size_t(i) * kFu], kFu, in_.begin());
  std::copy(g_n_.begin(), g_n_.end(), in_.begin() + kFu);
  UavTaskSummary(obs, i, &in_[kFu + kFg]);
  float least = 1.f, other[2];
  for (int v = 0; v < obs.num_uavs; ++v) {
    if (!obs.uav_mask[v]) continue;
    UavTaskSummary(obs, v, other);
    least = std::min(least, other[0]);
  }
  in_[kFu + kFg + 2] = in_[kFu + kFg] - least;
  const float* y = selector_.Forward(in_.data(), 1);
  out[0] = y[0];
  out[1] = y[1];
}

void DecoModel::SchedulerLogits(const DispatchObservation& obs, int i) {
  const int m = obs.num_tasks, width = kFu + kFz + kFg + 1;
  std::vector<int> tasks;
  for (int j = 0; j < m; ++j)
    if (obs.PairValid(i, j)) tasks.push_back(j);
  in_.resize(tasks.size() * width);
  for (size_t r = 0; r < tasks.size(); ++r) {
    float* row = &in_[r * width];
    const int j = tasks[r];
    std::copy_n(&uav_n_[size_t(i) * kFu], kFu, row);
    std::copy_n(&task_n_[size_t(j) * kFz], kFz, row + kFu);
    std::copy(g_n_.begin(), g_n_.end(), row + kFu + kFz);
    row[kFu + kFz + kFg] =
        static_cast<float>(obs.added_distance_m[size_t(i) * m + j] / kPairCostScaleM);
  }
  const float* y = scheduler_.Forward(in_.data(), static_cast<int>(tasks.size()));
  logits_.assign(m + 1, kMaskedLogitF);
  for (size_t r = 0; r < tasks.size(); ++r) logits_[tasks[r] + 1] = y[r];
}

MacroAction DecoModel::Decide(const DispatchObservation& obs, bool greedy, Rng* rng) {
  const int i = NextEvent(obs);
  if (i < 0) return MacroAction::Stop();
  Normalize(obs);
  float sel[2];
  SelectorLogits(obs, i, sel);
  if (ChooseIndex(sel, 2, greedy, rng) == 0) return {i, MacroAction::kNoTask};
  SchedulerLogits(obs, i);
  const int key = ChooseIndex(logits_.data(), obs.num_tasks + 1, greedy, rng);
  return {i, key - 1};
}

MacroAction DecoModel::Imitate(const DispatchObservation& obs, MacroAction teacher) {
  const int i = NextEvent(obs);
  if (i < 0) return MacroAction::Stop();
  return {i, teacher.uav == i ? teacher.task : MacroAction::kNoTask};
}

double DecoModel::AssignProbability(const DispatchObservation& obs, int i) {
  Normalize(obs);
  float sel[2];
  SelectorLogits(obs, i, sel);
  std::vector<double> p;
  SoftmaxOf(sel, 2, &p);
  return p[1];
}

std::vector<double> DecoModel::TaskProbabilities(const DispatchObservation& obs, int i) {
  Normalize(obs);
  SchedulerLogits(obs, i);
  std::vector<double> p;
  SoftmaxOf(logits_.data(), obs.num_tasks + 1, &p);
  return p;
}

double DecoModel::LogProb(const DispatchObservation& obs, MacroAction a) {
  Normalize(obs);
  float sel[2];
  SelectorLogits(obs, a.uav, sel);
  const double hi = std::max(sel[0], sel[1]);
  const double log_z = hi + std::log(std::exp(sel[0] - hi) + std::exp(sel[1] - hi));
  if (a.task == MacroAction::kNoTask) return sel[0] - log_z;
  return sel[1] - log_z + std::log(TaskProbabilities(obs, a.uav)[a.task + 1]);
}

}  // namespace tsrl
