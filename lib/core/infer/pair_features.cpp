#include "core/infer/pair_features.h"

#include <algorithm>

namespace tsrl {

void UavTaskSummary(const DispatchObservation& obs, int i, float out[2]) {
  const int m = obs.num_tasks;
  float cheapest = 1.f;
  int valid = 0;
  for (int j = 0; j < m; ++j) {
    if (!obs.pair_mask[size_t(i) * (m + 1) + j + 1]) continue;
    ++valid;
    cheapest = std::min(cheapest, PairCost(obs, i, j));
  }
  out[0] = cheapest;
  out[1] = static_cast<float>(double(valid) / m);
}

}  // namespace tsrl
