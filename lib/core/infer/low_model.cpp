#include "core/infer/low_model.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>

#include "core/infer/weights.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

double LowActionToFraction(double u, double min_fraction) {
  const double mid = (1 + min_fraction) / 2, half = (1 - min_fraction) / 2;
  return mid + half * std::clamp(u, -1.0, 1.0);
}

double CapFraction(double fraction, float margin_at_max, double plan_fraction) {
  return margin_at_max < 0 ? std::min(fraction, plan_fraction) : fraction;
}

void WriteLowModelInfo(const std::string& path, const LowModelInfo& info,
                       const std::string& extra_yaml) {
  std::string y = "kind: velocity-controller\n";
  y += "features: " + std::to_string(info.features) + "\n";
  y += "hidden: " + std::to_string(info.hidden) + "\n";
  y +=
      std::string("activation: ") + (info.activation == Activation::kTanh ? "tanh" : "relu") + "\n";
  y += "min_speed_fraction: " + FormatDouble(info.min_speed_fraction) + "\n";
  y += "plan_speed_fraction: " + FormatDouble(info.plan_speed_fraction) + "\n";
  y += std::string("safety_cap: ") + (info.safety_cap ? "true" : "false") + "\n";
  WriteFileAtomically(path, y + extra_yaml);
}

LowModelInfo ReadLowModelInfo(const std::string& path) {
  if (!FileExists(path))
    throw UsageError(
        "'" + path +
        "' not found: not a velocity-controller folder (train one with tsrl train-low)");
  try {
    YAML::Node n = YAML::LoadFile(path);
    if (n["kind"].as<std::string>("") != "velocity-controller")
      throw UsageError(path + ": kind is not velocity-controller");
    LowModelInfo info;
    info.features = n["features"].as<int>();
    info.hidden = n["hidden"].as<int>();
    info.min_speed_fraction = n["min_speed_fraction"].as<double>();
    info.plan_speed_fraction = n["plan_speed_fraction"].as<double>();
    info.safety_cap = n["safety_cap"] ? n["safety_cap"].as<bool>() : true;
    std::string act = n["activation"] ? n["activation"].as<std::string>() : "relu";
    if (act != "relu" && act != "tanh")
      throw UsageError(path + ": activation must be relu or tanh, not " + act);
    info.activation = act == "tanh" ? Activation::kTanh : Activation::kRelu;
    return info;
  } catch (const YAML::Exception& e) {
    throw UsageError(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

LowModel LowModel::FromWeights(const WeightFile& w, const LowModelInfo& info) {
  LowModel m;
  m.info_ = info;
  m.actor_ = Mlp::FromWeights(w, "actor", info.activation);
  if (m.actor_.in() != info.features || m.actor_.out() != 1)
    throw UsageError("velocity-controller actor maps " + std::to_string(m.actor_.in()) + " -> " +
                     std::to_string(m.actor_.out()) + ", expected " +
                     std::to_string(info.features) + " -> 1");
  const NamedTensor& mean = w.Get("obs_mean", {info.features});
  const NamedTensor& var = w.Get("obs_var", {info.features});
  const NamedTensor& count = w.Get("obs_count", {1});
  m.norm_.Set(std::vector<double>(mean.data.begin(), mean.data.end()),
              std::vector<double>(var.data.begin(), var.data.end()), count.data[0]);
  m.log_std_ = w.Get("log_std", {1}).data[0];
  return m;
}

LowModel LowModel::Load(const std::string& dir) {
  LowModelInfo info = ReadLowModelInfo(JoinPath(dir, "low.yaml"));
  std::string weights = JoinPath(dir, "policy.bin");
  if (!FileExists(weights)) throw UsageError("'" + weights + "' not found (train-low writes it)");
  return FromWeights(WeightFile::Load(weights), info);
}

const float* LowModel::Means(float* obs, int rows) {
  norm_.Normalize(obs, rows);
  return actor_.Forward(obs, rows);
}

}  // namespace tsrl
