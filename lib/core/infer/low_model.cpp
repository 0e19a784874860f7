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

void WriteLowModelCard(const std::string& dir, const LowModelCard& card) {
  // Numbers as their shortest round-trip text, so the card reads as it was computed.
  auto number = [](double v) { return FormatDouble(v); };
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "kind" << YAML::Value << "velocity-controller";
  y << YAML::Key << "features" << YAML::Value << card.info.features;
  y << YAML::Key << "hidden" << YAML::Value << card.info.hidden;
  y << YAML::Key << "activation" << YAML::Value
    << (card.info.activation == Activation::kTanh ? "tanh" : "relu");
  y << YAML::Key << "min_speed_fraction" << YAML::Value << number(card.info.min_speed_fraction);
  y << YAML::Key << "plan_speed_fraction" << YAML::Value << number(card.info.plan_speed_fraction);
  y << YAML::Key << "safety_cap" << YAML::Value << card.info.safety_cap;
  y << YAML::Key << "city" << YAML::Value << YAML::DoubleQuoted << card.city;
  y << YAML::Key << "selected_update" << YAML::Value << card.selected_update;
  y << YAML::Key << "selected_step" << YAML::Value << card.selected_step;
  y << YAML::Key << "val_profit" << YAML::Value << number(card.val_profit);
  y << YAML::Key << "minute_value" << YAML::Value << number(card.minute_value);
  y << YAML::Key << "init_fraction" << YAML::Value << number(card.init_fraction);
  y << YAML::EndMap;
  WriteFileAtomically(JoinPath(dir, "low.yaml"), std::string(y.c_str()) + "\n");
}

LowModelCard ReadLowModelCard(const std::string& dir) {
  const std::string path = JoinPath(dir, "low.yaml");
  if (!FileExists(path))
    throw UsageError(
        "'" + path +
        "' not found: not a velocity-controller folder (train one with tsrl train-low)");
  try {
    YAML::Node n = YAML::LoadFile(path);
    if (n["kind"].as<std::string>("") != "velocity-controller")
      throw UsageError(path + ": kind is not velocity-controller");
    LowModelCard card;
    LowModelInfo& info = card.info;
    info.features = n["features"].as<int>();
    info.hidden = n["hidden"].as<int>();
    info.min_speed_fraction = n["min_speed_fraction"].as<double>();
    info.plan_speed_fraction = n["plan_speed_fraction"].as<double>();
    info.safety_cap = n["safety_cap"] ? n["safety_cap"].as<bool>() : true;
    std::string act = n["activation"] ? n["activation"].as<std::string>() : "relu";
    if (act != "relu" && act != "tanh")
      throw UsageError(path + ": activation must be relu or tanh, not " + act);
    info.activation = act == "tanh" ? Activation::kTanh : Activation::kRelu;
    card.city = n["city"].as<std::string>("");
    card.selected_update = n["selected_update"].as<int>(-1);
    card.selected_step = n["selected_step"].as<int64_t>(-1);
    card.val_profit = n["val_profit"].as<double>(0);
    card.minute_value = n["minute_value"].as<double>(0);
    card.init_fraction = n["init_fraction"].as<double>(0);
    return card;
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
  LowModelInfo info = ReadLowModelCard(dir).info;
  std::string weights = JoinPath(dir, "policy.bin");
  if (!FileExists(weights)) throw UsageError("'" + weights + "' not found (train-low writes it)");
  return FromWeights(WeightFile::Load(weights), info);
}

const float* LowModel::Means(float* obs, int rows) {
  norm_.Normalize(obs, rows);
  return actor_.Forward(obs, rows);
}

}  // namespace tsrl
