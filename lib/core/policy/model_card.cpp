#include "core/policy/model_card.h"

#include <yaml-cpp/yaml.h>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/log.h"

namespace tsrl {

namespace {

// A model.yaml without an `architecture` block holds TSRL's widths at the top level
// (docs/formats.md §8.2).
constexpr const char* kLegacyArchitectureKeys[] = {"embed", "hidden", "head_hidden", "heads"};

template <typename T>
T Required(const YAML::Node& n, const char* key, const std::string& path) {
  if (!n[key]) throw UsageError(path + ": missing key '" + key + "'");
  return n[key].as<T>();
}

}  // namespace

int ModelCard::Architecture(const std::string& key) const {
  auto it = architecture.find(key);
  if (it == architecture.end())
    throw UsageError(path + ": architecture." + key + " is missing (the " + dispatcher +
                     " dispatcher needs it)");
  return it->second;
}

ModelCard ReadModelCard(const std::string& dir) {
  const std::string path = JoinPath(dir, "model.yaml");
  if (!FileExists(path))
    throw UsageError(
        "'" + dir +
        "' is not a trained dispatcher folder (no model.yaml); train one with tsrl train-high");
  ModelCard card;
  card.path = path;
  try {
    YAML::Node n = YAML::LoadFile(path);
    card.method = Required<std::string>(n, "method", path);
    card.dispatcher = Required<std::string>(n, "dispatcher", path);
    card.speed = Required<std::string>(n, "speed", path);
    card.low_dir = n["low_dir"] ? n["low_dir"].as<std::string>("") : "";
    card.baseline = n["baseline"] ? n["baseline"].as<bool>() : false;
    card.variant = n["variant"] ? n["variant"].as<std::string>() : card.dispatcher;
    if (n["architecture"]) {
      for (const auto& kv : n["architecture"])
        card.architecture[kv.first.as<std::string>()] = kv.second.as<int>();
    } else {
      for (const char* key : kLegacyArchitectureKeys)
        if (n[key]) card.architecture[key] = n[key].as<int>();
    }
    card.trained_uavs = n["trained_uavs"] ? n["trained_uavs"].as<int>() : 0;
    card.city = n["city"] ? n["city"].as<std::string>() : "";
    card.selected_update = n["selected_update"] ? n["selected_update"].as<int>() : -1;
    card.selected_step = n["selected_step"] ? n["selected_step"].as<int64_t>() : -1;
    card.val_profit = n["val_profit"] ? n["val_profit"].as<double>() : 0;
  } catch (const YAML::Exception& e) {
    throw UsageError(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  return card;
}

void WriteModelCard(const std::string& dir, const ModelCard& card) {
  YAML::Emitter y;
  y.SetDoublePrecision(17);
  y << YAML::BeginMap;
  y << YAML::Key << "method" << YAML::Value << YAML::DoubleQuoted << card.method;
  y << YAML::Key << "dispatcher" << YAML::Value << card.dispatcher;
  y << YAML::Key << "speed" << YAML::Value << card.speed;
  y << YAML::Key << "low_dir" << YAML::Value << YAML::DoubleQuoted << card.low_dir;
  y << YAML::Key << "baseline" << YAML::Value << card.baseline;
  y << YAML::Key << "variant" << YAML::Value << card.variant;
  y << YAML::Key << "architecture" << YAML::Value << YAML::BeginMap;
  for (const auto& [key, value] : card.architecture) y << YAML::Key << key << YAML::Value << value;
  y << YAML::EndMap;
  y << YAML::Key << "trained_uavs" << YAML::Value << card.trained_uavs;
  y << YAML::Key << "city" << YAML::Value << YAML::DoubleQuoted << card.city;
  y << YAML::Key << "selected_update" << YAML::Value << card.selected_update;
  y << YAML::Key << "selected_step" << YAML::Value << card.selected_step;
  y << YAML::Key << "val_profit" << YAML::Value << card.val_profit;
  y << YAML::EndMap;
  WriteFileAtomically(JoinPath(dir, "model.yaml"), std::string(y.c_str()) + "\n");
}

void WarnIfOtherCity(const std::string& trained_city, const std::string& city,
                     const std::string& what) {
  if (trained_city.empty() || city.empty() || trained_city == city) return;
  log::Warn("{} was trained in {}, not {}: it runs, but it learned another city's orders and wind",
            what, trained_city, city);
}

}  // namespace tsrl
