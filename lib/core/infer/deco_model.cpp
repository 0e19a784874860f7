#include "core/infer/deco_model.h"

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

DecoModel DecoModel::FromWeights(const WeightFile& w) {
  DecoModel d;
  d.norm_ = ObservationNormalizers::Load(w);
  d.selector_ = Mlp::FromWeights(w, "selector", Activation::kRelu);
  d.scheduler_ = Mlp::FromWeights(w, "scheduler", Activation::kRelu);
  return d;
}

void DecoModel::SelectorLogits(const DispatchObservation& obs, int i, float out[2]) {
  in_.resize(kFu + kFg + 3);
  std::copy_n(&rows_.uav[size_t(i) * kFu], kFu, in_.begin());
  std::copy(rows_.global.begin(), rows_.global.end(), in_.begin() + kFu);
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
    std::copy_n(&rows_.uav[size_t(i) * kFu], kFu, row);
    std::copy_n(&rows_.task[size_t(j) * kFz], kFz, row + kFu);
    std::copy(rows_.global.begin(), rows_.global.end(), row + kFu + kFz);
    row[kFu + kFz + kFg] = PairCost(obs, i, j);
  }
  const float* y = scheduler_.Forward(in_.data(), static_cast<int>(tasks.size()));
  logits_.assign(m + 1, kMaskedLogitF);
  for (size_t r = 0; r < tasks.size(); ++r) logits_[tasks[r] + 1] = y[r];
}

MacroAction DecoModel::Decide(const DispatchObservation& obs, bool greedy, Rng* rng) {
  const int i = events_.Next(obs);
  if (i < 0) return MacroAction::Stop();
  norm_.Apply(obs, &rows_);
  float sel[2];
  SelectorLogits(obs, i, sel);
  if (ChooseIndex(sel, 2, greedy, rng) == 0) return {i, MacroAction::kNoTask};
  SchedulerLogits(obs, i);
  const int key = ChooseIndex(logits_.data(), obs.num_tasks + 1, greedy, rng);
  return {i, key - 1};
}

MacroAction DecoModel::Imitate(const DispatchObservation& obs, MacroAction teacher) {
  const int i = events_.Next(obs);
  if (i < 0) return MacroAction::Stop();
  return {i, teacher.uav == i ? teacher.task : MacroAction::kNoTask};
}

double DecoModel::AssignProbability(const DispatchObservation& obs, int i) {
  norm_.Apply(obs, &rows_);
  float sel[2];
  SelectorLogits(obs, i, sel);
  std::vector<double> p;
  SoftmaxOf(sel, 2, &p);
  return p[1];
}

std::vector<double> DecoModel::TaskProbabilities(const DispatchObservation& obs, int i) {
  norm_.Apply(obs, &rows_);
  SchedulerLogits(obs, i);
  std::vector<double> p;
  SoftmaxOf(logits_.data(), obs.num_tasks + 1, &p);
  return p;
}

double DecoModel::LogProb(const DispatchObservation& obs, MacroAction a) {
  norm_.Apply(obs, &rows_);
  float sel[2];
  SelectorLogits(obs, a.uav, sel);
  const double hi = std::max(sel[0], sel[1]);
  const double log_z = hi + std::log(std::exp(sel[0] - hi) + std::exp(sel[1] - hi));
  if (a.task == MacroAction::kNoTask) return sel[0] - log_z;
  return sel[1] - log_z + std::log(TaskProbabilities(obs, a.uav)[a.task + 1]);
}

}  // namespace tsrl
