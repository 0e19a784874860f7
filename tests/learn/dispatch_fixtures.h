#pragma once
// Observations and batches for the dispatcher-network tests (tsrl_net_test and the
// conformance test over every registered learner).

#include <torch/torch.h>

#include <vector>

#include "core/infer/normalizer.h"
#include "core/infer/tsrl_model.h"
#include "core/sim/observation.h"
#include "core/util/rng.h"
#include "learn/dispatch_learner.h"

namespace tsrl {
namespace {

constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;

// A random observation with a random but legal mask pattern: some UAVs valid, each valid UAV
// with the null action and a random subset of the active tasks.
inline DispatchObservation RandomObs(int n, int m, uint64_t seed, double pair_density = 0.5) {
  Rng rng(seed);
  DispatchObservation obs;
  obs.Resize(n, m);
  for (auto& x : obs.uav) x = static_cast<float>(rng.Normal());
  for (auto& x : obs.task) x = static_cast<float>(rng.Normal());
  for (auto& x : obs.global) x = static_cast<float>(rng.Uniform());
  for (int j = 0; j < m; ++j) obs.task_mask[j] = rng.Uniform() < 0.7;
  for (int i = 0; i < n; ++i) {
    bool valid = false;
    for (int j = 0; j < m; ++j) {
      bool ok = obs.task_mask[j] && rng.Uniform() < pair_density;
      obs.pair_mask[size_t(i) * (m + 1) + j + 1] = ok;
      obs.added_distance_m[size_t(i) * m + j] = ok ? static_cast<float>(rng.Uniform(0, 8000)) : 0.f;
      valid |= ok;
    }
    obs.pair_mask[size_t(i) * (m + 1)] = valid;
    obs.uav_mask[i] = valid;
    obs.any_valid |= valid;
  }
  return obs;
}

// Normalisers with non-trivial statistics, so both paths really normalise.
struct Norms {
  RunningMeanStd u{kFu}, z{kFz}, g{kFg};
  Norms() {
    Rng rng(99);
    std::vector<float> a(200 * kFu), b(200 * kFz), c(200 * kFg);
    for (auto& x : a) x = static_cast<float>(rng.Normal(0.5, 2));
    for (auto& x : b) x = static_cast<float>(rng.Normal(-0.3, 1.5));
    for (auto& x : c) x = static_cast<float>(rng.Normal(0.1, 0.5));
    u.Update(a.data(), 200);
    z.Update(b.data(), 200);
    g.Update(c.data(), 200);
  }
};

// The observation as a batch of one, normalised as ObservationStore (learn/dispatch_learner.h)
// stores it for training.
inline DispatchBatch ToBatch(const DispatchObservation& obs, const Norms& nm) {
  const int n = obs.num_uavs, m = obs.num_tasks;
  std::vector<float> u = obs.uav, z = obs.task, g = obs.global, cost;
  nm.u.Normalize(u.data(), n);
  nm.z.Normalize(z.data(), m);
  nm.g.Normalize(g.data(), 1);
  for (float d : obs.added_distance_m) cost.push_back(static_cast<float>(d / kPairCostScaleM));
  auto bools = [](const std::vector<uint8_t>& v, std::vector<int64_t> shape) {
    return torch::tensor(std::vector<int64_t>(v.begin(), v.end())).view(shape).to(torch::kBool);
  };
  DispatchBatch b;
  b.uav = torch::tensor(u).view({1, n, kFu});
  b.task = torch::tensor(z).view({1, m, kFz});
  b.global = torch::tensor(g).view({1, kFg});
  b.pair_cost = torch::tensor(cost).view({1, n, m});
  std::vector<float> gain;
  for (int j = 0; j < m; ++j) gain.push_back(obs.task[size_t(j) * kFz + task_col::kCoverageGain]);
  b.raw_gain = torch::tensor(gain).view({1, m});
  b.uav_mask = bools(obs.uav_mask, {1, n});
  b.task_mask = bools(obs.task_mask, {1, m});
  b.pair_mask = bools(obs.pair_mask, {1, n, m + 1});
  return b;
}

}  // namespace
}  // namespace tsrl
