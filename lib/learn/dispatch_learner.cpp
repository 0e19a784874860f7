#include "learn/dispatch_learner.h"

#include <stdexcept>

#include "core/infer/pair_features.h"
#include "core/infer/weights.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {
constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;
}  // namespace

DispatchBatch SelectRows(const DispatchBatch& b, const torch::Tensor& index) {
  return {b.uav.index_select(0, index),
          b.task.index_select(0, index),
          b.global.index_select(0, index),
          b.uav_mask.index_select(0, index),
          b.task_mask.index_select(0, index),
          b.pair_mask.index_select(0, index),
          b.pair_cost.index_select(0, index),
          b.raw_gain.index_select(0, index),
          b.context.defined() ? b.context.index_select(0, index) : b.context};
}

void ObservationStore::Clear() {
  uav.clear(), task.clear(), global.clear(), pair_cost.clear(), raw_gain.clear(), context.clear();
  context_width = 0;
  uav_mask.clear(), task_mask.clear(), pair_mask.clear();
}

void ObservationStore::Add(const DispatchObservation& obs, const RunningMeanStd& nu,
                           const RunningMeanStd& nz, const RunningMeanStd& ng,
                           const std::vector<float>& row_context) {
  if (size() == 0) context_width = static_cast<int>(row_context.size());
  if (static_cast<int>(row_context.size()) != context_width)
    throw std::logic_error("ObservationStore: rows with different context widths");
  context.insert(context.end(), row_context.begin(), row_context.end());
  n = obs.num_uavs;
  m = obs.num_tasks;
  size_t at = uav.size();
  uav.insert(uav.end(), obs.uav.begin(), obs.uav.end());
  nu.Normalize(&uav[at], n);
  at = task.size();
  task.insert(task.end(), obs.task.begin(), obs.task.end());
  nz.Normalize(&task[at], m);
  for (int j = 0; j < m; ++j)
    raw_gain.push_back(obs.task[size_t(j) * kFz + task_col::kCoverageGain]);
  at = global.size();
  global.insert(global.end(), obs.global.begin(), obs.global.end());
  ng.Normalize(&global[at], 1);
  for (float d : obs.added_distance_m) pair_cost.push_back(static_cast<float>(d / kPairCostScaleM));
  uav_mask.insert(uav_mask.end(), obs.uav_mask.begin(), obs.uav_mask.end());
  task_mask.insert(task_mask.end(), obs.task_mask.begin(), obs.task_mask.end());
  pair_mask.insert(pair_mask.end(), obs.pair_mask.begin(), obs.pair_mask.end());
}

DispatchBatch ObservationStore::Tensors() {
  const int64_t b = size();
  auto bools = [](std::vector<uint8_t>& v, std::vector<int64_t> shape) {
    return torch::from_blob(v.data(), shape, torch::kUInt8).to(torch::kBool);
  };
  DispatchBatch t;
  t.uav = torch::from_blob(uav.data(), {b, n, kFu}, torch::kFloat32);
  t.task = torch::from_blob(task.data(), {b, m, kFz}, torch::kFloat32);
  t.global = torch::from_blob(global.data(), {b, kFg}, torch::kFloat32);
  t.pair_cost = torch::from_blob(pair_cost.data(), {b, n, m}, torch::kFloat32);
  t.raw_gain = torch::from_blob(raw_gain.data(), {b, m}, torch::kFloat32);
  t.context = context_width > 0
                  ? torch::from_blob(context.data(), {b, context_width}, torch::kFloat32)
                  : torch::zeros({b, 0}, torch::kFloat32);
  t.uav_mask = bools(uav_mask, {b, n});
  t.task_mask = bools(task_mask, {b, m});
  t.pair_mask = bools(pair_mask, {b, n, m + 1});
  return t;
}

torch::Tensor UavTaskSummary(const DispatchBatch& b) {
  const int64_t M = b.task.size(1);
  auto valid = b.pair_mask.narrow(2, 1, M);  // [B, N, M]
  auto cheapest = b.pair_cost.masked_fill(valid.logical_not(), 1.0).clamp_max(1.0).amin(-1, true);
  auto count = valid.to(torch::kFloat32).sum(-1, true) / double(M);
  return torch::cat({cheapest, count}, -1);  // [B, N, 2]
}

void ExportNormalizers(const RunningMeanStd& nu, const RunningMeanStd& nz, const RunningMeanStd& ng,
                       WeightFile* out) {
  SaveNormalizer(out, "norm_uav", nu);
  SaveNormalizer(out, "norm_task", nz);
  SaveNormalizer(out, "norm_global", ng);
}

}  // namespace tsrl
