#pragma once
// The velocity controller as evaluation and rollouts use it: the actor MLP over exported
// weights, the frozen observation normaliser and the action mapping (torch-free).
//
// Files in a train-low folder: policy.bin (tensors actor.k.weight/bias, critic.k.*, log_std,
// obs_mean, obs_var, obs_count) and low.yaml (features, hidden, speed fractions, provenance).

#include <cstdint>
#include <string>
#include <vector>

#include "core/infer/dense.h"
#include "core/infer/normalizer.h"

namespace tsrl {

class WeightFile;

// The policy's raw output u maps to an airspeed fraction mid + half * clamp(u, -1, 1) over
// [min_fraction, 1], so u = 0 (the initial mean) is the middle of the range.
double LowActionToFraction(double u, double min_fraction);

// The safety cap on the learned controller's airspeed: while the battery could not pay for the
// rest of the route at v_max (margin_at_max < 0, from the observation's last feature) the UAV
// flies no faster than its planning airspeed, so it never spends more than it was planned
// with; otherwise it may use the whole range.
double CapFraction(double fraction, float margin_at_max, double plan_fraction);

struct LowModelInfo {
  int features = 0, hidden = 0;
  double min_speed_fraction = 0, plan_speed_fraction = 0;
  bool safety_cap = true;
  Activation activation = Activation::kRelu;  // of the hidden layers
};

class LowModel {
 public:
  // Loads dir/policy.bin and dir/low.yaml; throws UsageError naming what is missing.
  static LowModel Load(const std::string& dir);
  static LowModel FromWeights(const WeightFile& weights, const LowModelInfo& info);

  const LowModelInfo& info() const { return info_; }
  const RunningMeanStd& normalizer() const { return norm_; }
  double log_std() const { return log_std_; }
  // Normalises `rows` raw observations in place and returns the actor means (valid until the
  // next call).
  const float* Means(float* observations, int rows);
  // The same for observations already normalised (training normalises with live statistics).
  const float* MeansOfNormalized(const float* observations, int rows) {
    return actor_.Forward(observations, rows);
  }

 private:
  LowModelInfo info_;
  Mlp actor_;
  RunningMeanStd norm_;
  double log_std_ = 0;
};

// low.yaml, the card of a train-low folder (docs/formats.md §8.1): what the controller needs
// besides its weights, the city it was trained in, and how model selection picked it.
struct LowModelCard {
  LowModelInfo info;
  std::string city;
  int selected_update = -1;
  int64_t selected_step = -1;
  double val_profit = 0;
  double minute_value = 0;   // cents per UAV-minute the micro reward priced
  double init_fraction = 0;  // the best-constant start, 0 for none
};

// Writes dir/low.yaml atomically.
void WriteLowModelCard(const std::string& dir, const LowModelCard& card);
// Reads dir/low.yaml; UsageError naming the file (and line) when it is missing or malformed.
LowModelCard ReadLowModelCard(const std::string& dir);

}  // namespace tsrl
