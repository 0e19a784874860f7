#include "core/policy/registry.h"

#include <map>
#include <mutex>

#include "core/policy/heuristics.h"
#include "core/policy/learned_dispatch.h"
#include "core/policy/rollout.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

struct Registry {
  std::map<std::string, DispatcherFactory> dispatchers;
  std::map<std::string, SpeedControllerFactory> speeds;
  std::vector<MethodSpec> methods;
  std::mutex mutex;
};

Registry& Get() {
  static Registry* registry = [] {
    auto* r = new Registry;
    RegisterHeuristics(&r->dispatchers, &r->speeds, &r->methods);
    RegisterLearnedDispatchers(&r->dispatchers, &r->methods);
    RegisterPlanners(&r->dispatchers, &r->methods);
    return r;
  }();
  return *registry;
}

template <class Map>
std::vector<std::string> Names(const Map& map) {
  std::vector<std::string> names;
  for (const auto& [name, factory] : map) names.push_back(name);
  return names;
}

}  // namespace

void RegisterDispatcher(const std::string& name, DispatcherFactory factory) {
  Registry& r = Get();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.dispatchers[name] = std::move(factory);
}

void RegisterSpeedController(const std::string& name, SpeedControllerFactory factory) {
  Registry& r = Get();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.speeds[name] = std::move(factory);
}

void RegisterMethod(MethodSpec spec) {
  Registry& r = Get();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (auto& m : r.methods)
    if (m.name == spec.name) {
      m = std::move(spec);
      return;
    }
  r.methods.push_back(std::move(spec));
}

template <class Map>
typename Map::mapped_type Lookup(const Map& map, const std::string& name, const char* kind) {
  Registry& r = Get();
  std::lock_guard<std::mutex> lock(r.mutex);
  auto it = map.find(name);
  if (it == map.end())
    throw UsageError("unknown " + std::string(kind) + " '" + name +
                     "' (registered: " + Join(Names(map), ", ") + ")");
  return it->second;
}

std::unique_ptr<Dispatcher> MakeDispatcher(const std::string& name,
                                           const ComponentContext& context) {
  return Lookup(Get().dispatchers, name, "dispatcher")(context);
}

std::unique_ptr<SpeedController> MakeSpeedController(const std::string& name,
                                                     const ComponentContext& context) {
  return Lookup(Get().speeds, name, "speed controller")(context);
}

const MethodSpec& FindMethod(const std::string& name) {
  Registry& r = Get();
  std::lock_guard<std::mutex> lock(r.mutex);
  const std::string key = NameKey(name);
  for (const auto& m : r.methods) {
    if (NameKey(m.name) == key) return m;
    for (const auto& a : m.aliases)
      if (NameKey(a) == key) return m;
  }
  std::vector<std::string> names;
  for (const auto& m : r.methods) names.push_back(m.name);
  throw UsageError("unknown method '" + name + "' (registered: " + Join(names, ", ") + ")");
}

std::vector<std::string> DispatcherNames() {
  Registry& r = Get();
  std::lock_guard<std::mutex> lock(r.mutex);
  return Names(r.dispatchers);
}

std::vector<std::string> SpeedControllerNames() {
  Registry& r = Get();
  std::lock_guard<std::mutex> lock(r.mutex);
  return Names(r.speeds);
}

std::vector<MethodSpec> Methods() {
  Registry& r = Get();
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.methods;
}

}  // namespace tsrl
