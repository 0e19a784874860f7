#include "core/policy/tuned_speed.h"

#include <yaml-cpp/yaml.h>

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

void WriteTunedSpeeds(const std::string& path, const TunedSpeeds& t, const std::string& extra) {
  std::string y = "kind: tuned-speed\ndispatcher: " + t.dispatcher +
                  "\nfractions:  # fleet size: airspeed / v_max\n";
  for (const auto& [uavs, f] : t.fraction)
    y += "  " + std::to_string(uavs) + ": " + FormatDouble(f) + "\n";
  WriteFileAtomically(path, y + extra);
}

double TunedFractionFor(const TunedSpeeds& t, int uavs, const std::string& dir) {
  auto it = t.fraction.find(uavs);
  if (it == t.fraction.end())
    throw UsageError(JoinPath(dir, "tuned.yaml") + " has no speed for " + std::to_string(uavs) +
                     " UAVs; add it with tsrl tune-speed --uavs " + std::to_string(uavs) +
                     " --out " + dir);
  return it->second;
}

}  // namespace tsrl
