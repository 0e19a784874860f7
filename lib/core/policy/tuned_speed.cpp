#include "core/policy/tuned_speed.h"

#include <yaml-cpp/yaml.h>

#include <vector>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

TunedSpeeds ReadTunedSpeeds(const std::string& dir) {
  const std::string path = JoinPath(dir, "tuned.yaml");
  if (!FileExists(path))
    throw UsageError("'" + dir + "' has no tuned.yaml; make one with tsrl tune-speed --data DIR " +
                     "--out " + dir);
  TunedSpeeds t;
  try {
    YAML::Node n = YAML::LoadFile(path);
    t.dispatcher = n["dispatcher"].as<std::string>("");
    t.split = n["split"].as<std::string>("");
    t.days = n["days"].as<int>(0);
    t.seeds = n["seeds"].as<int>(0);
    for (const auto& kv : n["fractions"]) {
      double f = kv.second.as<double>();
      if (!(f > 0 && f <= 1))
        throw UsageError(path + ": fraction " + FormatDouble(f) + " not in (0, 1]");
      t.fraction[kv.first.as<int>()] = f;
    }
  } catch (const YAML::Exception& e) {
    throw UsageError(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (t.fraction.empty()) throw UsageError(path + ": no fractions");
  return t;
}

void WriteTunedSpeeds(const std::string& path, const TunedSpeeds& t) {
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "kind" << YAML::Value << "tuned-speed";
  y << YAML::Key << "dispatcher" << YAML::Value << t.dispatcher;
  y << YAML::Key << "fractions" << YAML::Value << YAML::BeginMap;  // fleet size: airspeed / v_max
  for (const auto& [uavs, f] : t.fraction)
    y << YAML::Key << uavs << YAML::Value << FormatDouble(f);  // shortest round-trip text
  y << YAML::EndMap;
  y << YAML::Key << "split" << YAML::Value << t.split;
  y << YAML::Key << "days" << YAML::Value << t.days;
  y << YAML::Key << "seeds" << YAML::Value << t.seeds;
  y << YAML::EndMap;
  WriteFileAtomically(path, std::string(y.c_str()) + "\n");
}

double TunedFractionFor(const TunedSpeeds& t, int uavs, const std::string& dir) {
  auto it = t.fraction.find(uavs);
  if (it != t.fraction.end()) return it->second;
  std::vector<std::string> fleets;
  std::map<int, double> all = t.fraction;
  all[uavs] = 0;
  for (const auto& [n, f] : all) fleets.push_back(std::to_string(n));
  // The episodes and dispatcher it was tuned with, so the advice retunes the same way.
  std::string same;
  if (!t.dispatcher.empty()) same += " --dispatcher " + t.dispatcher;
  if (!t.split.empty()) same += " --split " + t.split;
  if (t.days > 0) same += " --days " + std::to_string(t.days);
  if (t.seeds > 0) same += " --seeds " + std::to_string(t.seeds);
  throw UsageError(JoinPath(dir, "tuned.yaml") + " has no speed for " + std::to_string(uavs) +
                   " UAVs; tune every fleet size again (tune-speed rewrites the file) with tsrl "
                   "tune-speed --data CITY --uavs " +
                   Join(fleets, ",") + same + " --out " + dir);
}

}  // namespace tsrl
