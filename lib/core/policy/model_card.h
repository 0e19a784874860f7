#pragma once
// model.yaml, the card of a trained dispatcher folder (docs/formats.md §8.2): which learned method
// it is, how the tables name it, its default speed controller, the Stage I folder it was
// trained over, its architecture and how model selection picked it. One reader and one writer.

#include <cstdint>
#include <map>
#include <string>

namespace tsrl {

struct ModelCard {
  std::string method;      // as tables print it, e.g. "TSRL", "w/o SR", "DECO"
  std::string dispatcher;  // the learned method (core/policy/learned_methods.h), e.g. "tsrl"
  std::string speed = "learned";
  std::string low_dir;    // the velocity controller it was trained over (may be empty)
  bool baseline = false;  // counts as a baseline for the tables' Δ
  std::string variant;    // what train-high --method was (tsrl, wo-sr, deco, ...)
  std::map<std::string, int> architecture;  // e.g. embed: 128, heads: 4
  int trained_uavs = 0;
  std::string city;
  int selected_update = -1;
  int64_t selected_step = -1;
  double val_profit = 0;
  std::string path;  // the file it was read from, for error messages

  // architecture[key]; UsageError naming the file and the key when absent.
  int Architecture(const std::string& key) const;
};

// Reads dir/model.yaml. UsageError (exit 2) naming the folder, or the file and line.
ModelCard ReadModelCard(const std::string& dir);
// Writes dir/model.yaml atomically.
void WriteModelCard(const std::string& dir, const ModelCard& card);

// Warns when `what` (a trained model, "--low DIR") was trained in `trained_city` but is used in
// `city`: it runs, but it learned another city's orders and wind. Silent when either is unknown.
void WarnIfOtherCity(const std::string& trained_city, const std::string& city,
                     const std::string& what);

}  // namespace tsrl
