#pragma once
// Dispatchers, speed controllers and methods registered by name. `eval`, `ablate` and `sweep`
// only speak names: a method is a (dispatcher, speed controller) pair plus its family (a
// baseline, or TSRL and its ablations), and Δ in the tables is taken against the best baseline.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/policy/policy.h"

namespace tsrl {

class ModelStore;

// What a component may need to build itself.
struct ComponentContext {
  const Config* config = nullptr;
  std::string model_dir;  // a trained dispatcher (eval --model)
  std::string low_dir;    // a trained velocity controller (eval --low)
  std::string tuned_dir;  // tuned constant speeds (eval --tuned, from tsrl tune-speed)
  bool sample = false;    // learned dispatchers sample instead of taking the argmax
  // Where trained models come from when several components share them (eval); null = read
  // the folder.
  ModelStore* models = nullptr;
};

using DispatcherFactory = std::function<std::unique_ptr<Dispatcher>(const ComponentContext&)>;
using SpeedControllerFactory =
    std::function<std::unique_ptr<SpeedController>(const ComponentContext&)>;

struct MethodSpec {
  std::string name;        // as printed in tables, e.g. "SFG", "w/o SD"
  std::string dispatcher;  // registered dispatcher name
  std::string speed;       // default speed controller
  bool baseline = true;    // false for TSRL and its ablations
  std::string doc;
  std::vector<std::string> aliases;  // accepted on the command line, e.g. "wo-sd"
  // A learned method: the method name (model.yaml) of the trained folder it flies, and the
  // `train-high --method` that makes one. Empty for the heuristics.
  std::string model;
  std::string train_method;
  bool learned() const { return !model.empty(); }
};

void RegisterDispatcher(const std::string& name, DispatcherFactory factory);
void RegisterSpeedController(const std::string& name, SpeedControllerFactory factory);
void RegisterMethod(MethodSpec spec);

// Throw UsageError listing the registered names when `name` is unknown.
std::unique_ptr<Dispatcher> MakeDispatcher(const std::string& name,
                                           const ComponentContext& context);
std::unique_ptr<SpeedController> MakeSpeedController(const std::string& name,
                                                     const ComponentContext& context);
// Case-insensitive, aliases accepted.
const MethodSpec& FindMethod(const std::string& name);

std::vector<std::string> DispatcherNames();
std::vector<std::string> SpeedControllerNames();
std::vector<MethodSpec> Methods();

}  // namespace tsrl
