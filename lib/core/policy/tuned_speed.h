#pragma once
// The `tuned` speed controller (docs/methods.md §10): a constant airspeed fraction per fleet
// size, the one with the highest J on the validation episodes, as `tsrl tune-speed` chose it
// and wrote it to DIR/tuned.yaml. It flies and plans at that fraction, like `fixed`.

#include <map>
#include <string>

namespace tsrl {

struct TunedSpeeds {
  std::string dispatcher;          // the dispatcher it was tuned under
  std::map<int, double> fraction;  // fleet size -> airspeed / v_max
  // The validation episodes it was tuned on (provenance).
  std::string split;
  int days = 0, seeds = 0;
};

// Reads DIR/tuned.yaml; throws UsageError naming the file when it is missing or malformed.
TunedSpeeds ReadTunedSpeeds(const std::string& dir);
void WriteTunedSpeeds(const std::string& path, const TunedSpeeds& tuned);
// The fraction for `uavs`; throws UsageError naming the folder and the command that adds it
// (with every fleet size already tuned: tune-speed rewrites tuned.yaml).
double TunedFractionFor(const TunedSpeeds& tuned, int uavs, const std::string& dir);

}  // namespace tsrl
