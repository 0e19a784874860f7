// The Python module `tsrl._tsrl` (docs/python.md): the torch-free core as a batched environment,
// the heuristics on an observation, and `tsrl eval` with a Python policy's episodes. Thin: the
// work is lib/core's (gym/vector_env.h, eval/eval.h); this file converts between numpy and C++
// and turns the core's errors into Python's (UsageError -> ValueError, with the same message).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/config/config.h"
#include "core/config/presets.h"
#include "core/data/city.h"
#include "core/eval/eval.h"
#include "core/gym/vector_env.h"
#include "core/policy/registry.h"
#include "core/sim/feature_columns.h"
#include "core/util/atomic_file.h"
#include "core/util/build_info.h"
#include "core/util/civil_time.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/rng.h"
#include "core/util/strings.h"
#include "core/weather/weather.h"

namespace py = pybind11;

namespace tsrl::python {
namespace {

// A dict key made once, interned (the literal's address is its identity): the dicts of every
// step (obs, info, a finished day's metrics) then cost no string allocations or hashing.
py::handle Key(const char* literal) {
  static auto* keys = new std::unordered_map<const char*, PyObject*>;  // never freed
  auto [it, added] = keys->try_emplace(literal, nullptr);
  if (added) it->second = PyUnicode_InternFromString(literal);
  return it->second;
}

// A processed city folder, loaded once and shared by every environment made from it.
struct PyCity {
  std::string path;
  std::shared_ptr<const City> city;
  std::shared_ptr<const WeatherSeries> weather;
  Config config;  // the folder's config.yaml: what `tsrl eval --data PATH` starts from
};

PyCity LoadPyCity(const std::string& path) {
  PyCity c;
  c.path = path;
  const std::string base = JoinPath(path, "config.yaml");
  if (!FileExists(base))
    throw UsageError("'" + path + "' is not a city folder (no config.yaml); make one with " +
                     "tsrl preprocess");
  c.config = LoadConfigOver(base, {}, {});
  c.city = std::make_shared<City>(LoadCity(path));
  c.weather = std::make_shared<WeatherSeries>(ReadWeatherCsv(JoinPath(path, "weather.csv")));
  // The same check ScenarioSource::FromCityFolder makes for the CLI.
  WindField wind(*c.weather);
  for (const auto& day : c.city->days)
    if (!wind.Covers(day.date))
      throw UsageError(JoinPath(path, "weather.csv") + " does not cover " +
                       FormatIsoDate(day.date) + "; rerun tsrl fetch-weather for the city's dates");
  return c;
}

Date ParseDateArg(const std::string& text, const std::string& what) {
  auto date = ParseIsoDate(text);
  if (!date) throw UsageError(what + ": '" + text + "' is not a date (YYYY-MM-DD)");
  return *date;
}

std::vector<EpisodeKey> ParseEpisodes(const std::vector<std::pair<std::string, int64_t>>& list) {
  std::vector<EpisodeKey> out;
  for (size_t k = 0; k < list.size(); ++k) {
    if (list[k].second < 0)
      throw UsageError("episodes[" + std::to_string(k) + "]: the seed must be >= 0");
    out.push_back({ParseDateArg(list[k].first, "episodes[" + std::to_string(k) + "]"),
                   static_cast<uint64_t>(list[k].second)});
  }
  return out;
}

py::dict MetricsDict(const EpisodeMetrics& m) {
  py::dict d;
  d[Key("profit")] = m.profit;
  d[Key("sensing_profit")] = m.sensing_profit;
  d[Key("delivery_profit")] = m.delivery_profit;
  d[Key("energy_cost")] = m.energy_cost;
  d[Key("phi")] = m.phi;
  d[Key("orders_total")] = m.orders_total;
  d[Key("orders_done")] = m.orders_done;
  d[Key("orders_late")] = m.orders_late;
  d[Key("orders_timed_out")] = m.orders_timed_out;
  d[Key("orders_unserved")] = m.orders_unserved();
  d[Key("sensing_total")] = m.sensing_total;
  d[Key("sensing_done")] = m.sensing_done;
  d[Key("sensing_expired")] = m.sensing_expired();
  d[Key("energy_kj")] = m.energy_j / 1000;
  d[Key("upper_bound")] = m.upper_bound;
  d[Key("forced_returns")] = m.forced_returns;
  d[Key("uavs_stranded")] = m.uavs_stranded;
  return d;
}

// The batched environment with its numpy buffers, which every step overwrites in place.
class PyVectorEnv {
 public:
  PyVectorEnv(const PyCity& city, const Config& config, VectorEnvOptions options) {
    auto source = std::make_shared<ScenarioSource>(config, city.city, city.weather);
    env_ = std::make_unique<VectorDispatchEnv>(source, config, std::move(options));
    AllocateObservation();
    NewPerEnvArrays();
    actions_.resize(env_->num_envs());
  }

  py::tuple Reset(std::optional<int64_t> seed) {
    if (seed && *seed < 0) throw UsageError("reset: the seed must be >= 0");
    Busy busy(this);
    NewPerEnvArrays();
    {
      py::gil_scoped_release release;
      env_->Reset(seed ? std::optional<uint64_t>(*seed) : std::nullopt, buffers_);
    }
    return py::make_tuple(Observation(), Info());
  }

  py::tuple Step(const py::handle& actions) {
    Busy busy(this);
    ParseActions(actions);
    NewPerEnvArrays();
    {
      py::gil_scoped_release release;
      const auto t0 = std::chrono::steady_clock::now();
      env_->Step(actions_, buffers_);
      step_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    return py::make_tuple(Observation(), reward_, terminated_, truncated_, Info());
  }

  // The same stepping driven from C++ with uniformly random valid decisions (the null action
  // included, as tsrl.random_valid_actions draws them): the benchmark's reference rate.
  // Returns the seconds `steps` steps took.
  double StepRandomly(int steps, uint64_t seed) {
    if (!env_->started()) throw UsageError("call reset() before step_randomly()");
    Busy busy(this);
    py::gil_scoped_release release;
    Rng rng(seed);
    std::vector<int> valid;
    const int u = env_->num_uavs(), width = env_->num_tasks() + 1;
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < steps; ++k) {
      for (int e = 0; e < env_->num_envs(); ++e) {
        const DispatchObservation& obs = env_->observation(e);
        valid.clear();
        for (int p = 0; p < u * width; ++p)
          if (obs.pair_mask[p]) valid.push_back(p);
        const int pick = valid[rng.UniformInt(valid.size())];
        actions_[e].assign(1, MacroAction{pick / width, pick % width - 1});
      }
      env_->Step(actions_, buffers_);
    }
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  // The seconds every step() call so far spent in the C++ step itself, without the GIL: the
  // rest of a call's wall time is the binding's overhead (bench/python_env_bench.py).
  double step_seconds() const { return step_seconds_; }

  int num_envs() const { return env_->num_envs(); }
  int num_uavs() const { return env_->num_uavs(); }
  int num_tasks() const { return env_->num_tasks(); }

 private:
  // One call at a time: the GIL is released while the environments step, so a second Python
  // thread could otherwise step the same environments (and their buffers) concurrently.
  // Checked and set under the GIL.
  class Busy {
   public:
    explicit Busy(PyVectorEnv* env) : env_(env) {
      if (env_->busy_)
        throw tsrl::RuntimeError(
            "this DispatchEnv is being stepped by another thread; give each thread its own");
      env_->busy_ = true;
    }
    ~Busy() { env_->busy_ = false; }

   private:
    PyVectorEnv* env_;
  };

  // The observation arrays the environments write into (docs/python.md: reused in place). The
  // caller gets views of arrays this object owns: numpy refuses to resize an array that does
  // not own its memory, where resizing an owner (refcheck=False) would free the memory the
  // environments write into.
  void AllocateObservation() {
    const py::ssize_t n = env_->num_envs(), u = env_->num_uavs(), t = env_->num_tasks();
    buffers_.uav = View(uav_, {n, u, py::ssize_t(DispatchObservation::kUavFeatures)});
    buffers_.task = View(task_, {n, t, py::ssize_t(DispatchObservation::kTaskFeatures)});
    buffers_.global = View(global_, {n, py::ssize_t(DispatchObservation::kGlobalFeatures)});
    buffers_.uav_mask = reinterpret_cast<uint8_t*>(View(uav_mask_, {n, u}));
    buffers_.task_mask = reinterpret_cast<uint8_t*>(View(task_mask_, {n, t}));
    buffers_.pair_mask = reinterpret_cast<uint8_t*>(View(pair_mask_, {n, u, t + 1}));
    buffers_.carrying = reinterpret_cast<uint8_t*>(View(carrying_, {n, u}));
    buffers_.added_distance_m = View(added_, {n, u, t});
    buffers_.distance_m = View(distance_, {n, u, t});
  }

  // `view` set to a view of a new array of `shape`, which it keeps alive as its base; returns
  // the memory.
  template <typename T>
  T* View(py::array_t<T>& view, std::vector<py::ssize_t> shape) {
    py::array_t<T> owner(shape);
    T* data = owner.mutable_data();
    view = py::array_t<T>(shape, data, owner);
    return data;
  }

  // The per-environment values (reward, terminated, info) are new arrays at every call, so a
  // caller may keep them; the observation arrays are the buffers reused in place (documented).
  void NewPerEnvArrays() {
    const py::ssize_t n = env_->num_envs();
    for (auto* a :
         {&reward_, &timeout_, &shape_, &profit_, &sensing_, &delivery_, &energy_, &time_})
      *a = py::array_t<double>(n);
    terminated_ = py::array_t<bool>(n);
    truncated_ = py::array_t<bool>(n);
    std::fill_n(truncated_.mutable_data(), n, false);  // a day always ends by its clock
    step_ = py::array_t<int32_t>(n);
    day_ = py::array_t<int32_t>(n);
    seed_ = py::array_t<int64_t>(n);
    buffers_.reward = reward_.mutable_data();
    buffers_.reward_timeout = timeout_.mutable_data();
    buffers_.reward_shape = shape_.mutable_data();
    buffers_.terminated = reinterpret_cast<uint8_t*>(terminated_.mutable_data());
    buffers_.profit = profit_.mutable_data();
    buffers_.sensing_profit = sensing_.mutable_data();
    buffers_.delivery_profit = delivery_.mutable_data();
    buffers_.energy_cost = energy_.mutable_data();
    buffers_.time_min = time_.mutable_data();
    buffers_.micro_step = step_.mutable_data();
    buffers_.day = day_.mutable_data();
    buffers_.episode_seed = seed_.mutable_data();
  }

  py::dict Observation() const {
    py::dict obs;  // in the order of docs/python.md's table
    obs[Key("uav")] = uav_;
    obs[Key("task")] = task_;
    obs[Key("global")] = global_;
    obs[Key("uav_mask")] = uav_mask_;
    obs[Key("task_mask")] = task_mask_;
    obs[Key("pair_mask")] = pair_mask_;
    obs[Key("added_distance_m")] = added_;
    obs[Key("distance_m")] = distance_;
    obs[Key("carrying")] = carrying_;
    return obs;
  }

  py::dict Info() const {
    py::dict info;
    info[Key("reward_timeout")] = timeout_;
    info[Key("reward_shape")] = shape_;
    info[Key("profit")] = profit_;
    info[Key("sensing_profit")] = sensing_;
    info[Key("delivery_profit")] = delivery_;
    info[Key("energy_cost")] = energy_;
    info[Key("time_min")] = time_;
    info[Key("micro_step")] = step_;
    info[Key("day")] = day_;
    info[Key("episode_seed")] = seed_;
    py::list finished;
    for (const auto& f : env_->finished()) {
      py::dict d = MetricsDict(f.metrics);
      d[Key("env")] = f.env;
      d[Key("date")] = FormatIsoDate(f.key.date);
      d[Key("seed")] = f.key.seed;
      finished.append(d);
    }
    info[Key("final")] = finished;
    return info;
  }

  MacroAction ParsePair(const py::handle& item, size_t e) const {
    auto fail = [&](const std::string& why) {
      return InvalidAction("env " + std::to_string(e) + ": action " +
                           py::repr(item).cast<std::string>() + " " + why +
                           "; no environment was changed");
    };
    if (!py::isinstance<py::sequence>(item) || IsText(item))
      throw fail("is not a (uav, task) pair");
    auto seq = py::reinterpret_borrow<py::sequence>(item);
    if (seq.size() != 2) throw fail("is not a (uav, task) pair");
    MacroAction a;
    int* fields[2] = {&a.uav, &a.task};
    for (size_t k = 0; k < 2; ++k) {
      py::object v = seq[k];
      // Booleans (Python's and numpy's) and floats are not indices, though bool has __index__.
      if (py::isinstance<py::bool_>(v) || py::isinstance<py::float_>(v) || IsNumpyBool(v) ||
          !py::hasattr(v, "__index__"))
        throw fail("has a non-integer entry");
      int64_t x = 0;
      try {
        x = v.attr("__index__")().cast<int64_t>();
      } catch (py::error_already_set& error) {
        // A float array's __index__ raises TypeError; anything else (KeyboardInterrupt in a
        // user's __index__) is the caller's to see.
        if (!error.matches(PyExc_TypeError)) throw;
        throw fail("has a non-integer entry");
      } catch (const py::cast_error&) {  // beyond int64
        throw fail("has an index out of range");
      }
      if (x < -1 || x > 1'000'000'000) throw fail("has an index out of range");
      *fields[k] = static_cast<int>(x);
    }
    return a;
  }

  static bool IsText(const py::handle& h) {
    return py::isinstance<py::str>(h) || py::isinstance<py::bytes>(h) || PyByteArray_Check(h.ptr());
  }

  static bool IsNumpyBool(const py::handle& h) {
    if (!py::hasattr(h, "dtype")) return false;
    py::object dtype = h.attr("dtype");
    return py::hasattr(dtype, "kind") && dtype.attr("kind").cast<std::string>() == "b";
  }

  // numpy.ma.MaskedArray: read as an array, its masked entries would be taken as actions.
  static bool IsMaskedArray(const py::handle& h) {
    static const py::handle masked =  // kept for the process's life, as numpy.ma itself is
        py::object(py::module_::import("numpy.ma").attr("MaskedArray")).release();
    return py::isinstance(h, masked);
  }

  static InvalidAction MaskedActionError(const std::string& what) {
    return InvalidAction(what +
                         " is a masked array (numpy.ma), whose mask would be ignored; give a "
                         "plain integer array or list, with the action meant for every entry; "
                         "no environment was changed");
  }

  // An entry of a pair: not itself a sequence of entries (a string and a 0-d array are one).
  static bool IsScalarEntry(const py::handle& h) {
    if (!py::isinstance<py::sequence>(h) || IsText(h)) return true;
    return py::hasattr(h, "ndim") && py::cast<int>(h.attr("ndim")) == 0;
  }

  // An integer array of shape (num_envs, 2): one decision per environment. Or a sequence of
  // num_envs items, each a (uav, task) pair or a sequence of them (several decisions, in order).
  void ParseActions(const py::handle& actions) {
    const size_t n = env_->num_envs();
    for (auto& list : actions_) list.clear();
    if (py::isinstance<py::array>(actions)) {
      if (IsMaskedArray(actions)) throw MaskedActionError("actions");
      auto array = py::reinterpret_borrow<py::array>(actions);
      const char kind = array.dtype().kind();
      if (kind != 'i' && kind != 'u')
        throw InvalidAction("actions must be an integer array, not " +
                            py::str(array.dtype()).cast<std::string>());
      if (array.ndim() != 2 || size_t(array.shape(0)) != n || array.shape(1) != 2)
        throw InvalidAction("actions must have shape (" + std::to_string(n) + ", 2), not " +
                            py::str(array.attr("shape")).cast<std::string>());
      // Unsigned values above int64's range would wrap in a cast to int64: read them as such.
      auto as64 = py::array_t<int64_t, py::array::c_style | py::array::forcecast>(array);
      std::optional<py::array_t<uint64_t, py::array::c_style | py::array::forcecast>> unsigned64;
      if (kind == 'u')
        unsigned64 = py::array_t<uint64_t, py::array::c_style | py::array::forcecast>(array);
      auto view = as64.unchecked<2>();
      for (size_t e = 0; e < n; ++e) {
        int64_t uav = view(e, 0), task = view(e, 1);
        if (unsigned64) {
          auto u = unsigned64->unchecked<2>();
          uav = u(e, 0) > 1'000'000'000u ? INT64_MAX : static_cast<int64_t>(u(e, 0));
          task = u(e, 1) > 1'000'000'000u ? INT64_MAX : static_cast<int64_t>(u(e, 1));
        }
        if (uav < -1 || uav > 1'000'000'000 || task < -1 || task > 1'000'000'000) {
          // The values as given (an unsigned one is shown unsigned).
          auto shown = [&](size_t k) {
            return unsigned64 ? std::to_string(unsigned64->unchecked<2>()(e, k))
                              : std::to_string(view(e, k));
          };
          throw InvalidAction("env " + std::to_string(e) + ": action (" + shown(0) + ", " +
                              shown(1) + ") has an index out of range; no environment was changed");
        }
        actions_[e].push_back({static_cast<int>(uav), static_cast<int>(task)});
      }
      return;
    }
    if (!py::isinstance<py::sequence>(actions) || IsText(actions))
      throw InvalidAction("actions must be an integer array of shape (" + std::to_string(n) +
                          ", 2) or a list of one entry per environment");
    auto seq = py::reinterpret_borrow<py::sequence>(actions);
    if (seq.size() != n)
      throw InvalidAction("step needs one action per environment: " + std::to_string(n) +
                          " environments, " + std::to_string(seq.size()) + " actions");
    for (size_t e = 0; e < n; ++e) {
      py::object item = seq[e];
      if (py::isinstance<py::array>(item) && IsMaskedArray(item))
        throw MaskedActionError("env " + std::to_string(e) + ": action");
      if (IsPair(item)) {
        actions_[e].push_back(ParsePair(item, e));
      } else if (py::isinstance<py::sequence>(item) && !IsText(item)) {
        if (IsFlat(item)) throw ParsePairError(item, e);  // (0, 1, 2): a pair of the wrong size
        for (py::handle pair : item) actions_[e].push_back(ParsePair(pair, e));
      } else {
        throw InvalidAction("env " + std::to_string(e) + ": action " +
                            py::repr(item).cast<std::string>() +
                            " is neither a (uav, task) pair nor a list of them");
      }
    }
  }

  // (3, 7) rather than [(3, 7), (4, -1)]: two entries, neither a sequence of entries.
  static bool IsPair(const py::handle& item) {
    if (!py::isinstance<py::sequence>(item) || IsText(item)) return false;
    auto seq = py::reinterpret_borrow<py::sequence>(item);
    return seq.size() == 2 && IsScalarEntry(seq[0]) && IsScalarEntry(seq[1]);
  }

  // A non-empty sequence of entries, none a sequence: meant as one pair, whatever its length.
  static bool IsFlat(const py::handle& item) {
    auto seq = py::reinterpret_borrow<py::sequence>(item);
    if (seq.size() == 0) return false;
    for (size_t k = 0; k < seq.size(); ++k)
      if (!IsScalarEntry(seq[k])) return false;
    return true;
  }

  InvalidAction ParsePairError(const py::handle& item, size_t e) const {
    return InvalidAction("env " + std::to_string(e) + ": action " +
                         py::repr(item).cast<std::string>() +
                         " is not a (uav, task) pair; no environment was changed");
  }

  std::unique_ptr<VectorDispatchEnv> env_;
  VectorEnvBuffers buffers_;
  std::vector<std::vector<MacroAction>> actions_;
  py::array_t<float> uav_, task_, global_, added_, distance_;
  py::array_t<bool> uav_mask_, task_mask_, pair_mask_, carrying_, terminated_, truncated_;
  py::array_t<double> reward_, timeout_, shape_, profit_, sensing_, delivery_, energy_, time_;
  py::array_t<int32_t> step_, day_;
  py::array_t<int64_t> seed_;
  double step_seconds_ = 0;
  bool busy_ = false;
};

// A registered heuristic dispatcher deciding on a batch observation, one per environment.
class PyHeuristic {
 public:
  PyHeuristic(const std::string& name, uint64_t seed) : seed_(seed) {
    const MethodSpec& spec = FindMethod(name);
    if (spec.learned())
      throw UsageError("heuristic('" + name + "'): " + spec.name +
                       " is a learned method; tsrl.evaluate(models=DIR) flies it");
    dispatcher_ = spec.dispatcher;
    config_ = LoadConfig({}, {});
    (void)Make();  // an unknown or unusable dispatcher fails now
  }

  py::array_t<int64_t> Decide(const py::dict& obs) {
    auto uav_mask = ObsArray<uint8_t>(obs, "uav_mask");
    auto task_mask = ObsArray<uint8_t>(obs, "task_mask");
    auto pair_mask = ObsArray<uint8_t>(obs, "pair_mask");
    auto carrying = ObsArray<uint8_t>(obs, "carrying");
    auto added = ObsArray<float>(obs, "added_distance_m");
    auto distance = ObsArray<float>(obs, "distance_m");
    if (pair_mask.ndim() != 3 || added.ndim() != 3)
      throw UsageError("heuristic: obs['pair_mask'] must be (num_envs, uavs, tasks + 1)");
    const int n = static_cast<int>(pair_mask.shape(0)), u = static_cast<int>(pair_mask.shape(1)),
              t = static_cast<int>(pair_mask.shape(2)) - 1;
    if (added.shape(0) != n || added.shape(1) != u || added.shape(2) != t ||
        distance.size() != added.size() || uav_mask.size() != n * u || task_mask.size() != n * t ||
        carrying.size() != n * u)
      throw UsageError("heuristic: the obs arrays' shapes do not match");
    while (static_cast<int>(dispatchers_.size()) < n) dispatchers_.push_back(Make());
    py::array_t<int64_t> out({n, 2});
    auto o = out.mutable_unchecked<2>();
    for (int e = 0; e < n; ++e) {
      obs_.Resize(u, t);
      auto fill = [&](auto& to, const auto& from, size_t count) {
        std::copy_n(from.data() + size_t(e) * count, count, to.begin());
      };
      fill(obs_.uav_mask, uav_mask, u);
      fill(obs_.task_mask, task_mask, t);
      fill(obs_.pair_mask, pair_mask, size_t(u) * (t + 1));
      fill(obs_.carrying, carrying, u);
      fill(obs_.added_distance_m, added, size_t(u) * t);
      fill(obs_.distance_m, distance, size_t(u) * t);
      obs_.any_valid =
          std::any_of(obs_.uav_mask.begin(), obs_.uav_mask.end(), [](uint8_t v) { return v != 0; });
      if (!obs_.any_valid) {
        o(e, 0) = -1;
        o(e, 1) = -1;
        continue;
      }
      MacroAction a = dispatchers_[e]->Decide(obs_);
      o(e, 0) = a.uav;
      o(e, 1) = a.task;
    }
    return out;
  }

 private:
  template <typename T>
  static py::array_t<T, py::array::c_style | py::array::forcecast> ObsArray(const py::dict& obs,
                                                                            const char* key) {
    const std::string what = std::string("heuristic: obs['") + key + "']";
    if (!obs.contains(key)) throw UsageError(std::string("heuristic: obs has no '") + key + "'");
    py::array array = py::array::ensure(obs[key]);  // null when it cannot be an array
    try {
      if (array) return py::array_t<T, py::array::c_style | py::array::forcecast>(array);
    } catch (py::error_already_set& error) {
      if (!error.matches(PyExc_ValueError) && !error.matches(PyExc_TypeError)) throw;
    }
    throw UsageError(what + " is not a numeric array");
  }

  std::unique_ptr<Dispatcher> Make() const {
    ComponentContext context;
    context.config = &config_;
    auto d = MakeDispatcher(dispatcher_, context);
    d->Reset(seed_);
    return d;
  }

  uint64_t seed_;
  std::string dispatcher_;
  Config config_;
  std::vector<std::unique_ptr<Dispatcher>> dispatchers_;
  DispatchObservation obs_;
};

py::dict SummaryDict(const SummaryRow& r) {
  py::dict d;
  d[Key("city")] = r.city;
  d[Key("synthetic")] = r.synthetic;
  d[Key("method")] = r.method;
  d[Key("baseline")] = r.baseline;
  d[Key("uavs")] = r.uavs;
  d[Key("profit_mean")] = r.profit_mean;
  d[Key("profit_std")] = r.profit_std;
  py::object none = py::none();
  d[Key("delta_vs_best_baseline")] = r.has_delta ? py::float_(r.delta_vs_best_baseline) : none;
  d[Key("delta_ci_low")] = r.has_delta ? py::float_(r.delta_ci_low) : none;
  d[Key("delta_ci_high")] = r.has_delta ? py::float_(r.delta_ci_high) : none;
  d[Key("delta_significant")] = r.has_delta ? py::bool_(r.delta_significant) : none;
  d[Key("p_improve")] = r.has_delta ? py::float_(r.p_improve) : none;
  d[Key("p_improve_low")] = r.has_delta ? py::float_(r.p_improve_low) : none;
  d[Key("p_improve_high")] = r.has_delta ? py::float_(r.p_improve_high) : none;
  d[Key("decision_ms")] = r.decision_ms;
  d[Key("profit_over_ub")] = r.profit_over_ub;
  d[Key("profit_iqm")] = r.profit_iqm;
  d[Key("runs")] = r.runs;
  // Over several training runs (docs/python.md §4): the spread between them and the training
  // seed's share of the Δ's variance; None with one run.
  d[Key("train_std")] = std::isnan(r.train_std) ? none : py::float_(r.train_std);
  d[Key("train_share")] =
      r.has_delta && !std::isnan(r.train_share) ? py::float_(r.train_share) : none;
  d[Key("delta_interval")] = !r.has_delta           ? none
                             : r.delta_bootstrapped ? py::str("two-level-bootstrap")
                                                    : py::str("paired-t");
  d[Key("days")] = r.days;
  d[Key("seeds")] = r.seeds;
  d[Key("speed")] = r.speed;
  d[Key("reference")] = r.reference;
  d[Key("delta_vs_reference")] = r.has_reference_delta ? py::float_(r.delta_vs_reference) : none;
  d[Key("reference_ci_low")] = r.has_reference_delta ? py::float_(r.reference_ci_low) : none;
  d[Key("reference_ci_high")] = r.has_reference_delta ? py::float_(r.reference_ci_high) : none;
  return d;
}

// One episode a Python policy played, as results.csv's row.
ResultRow PolicyRow(const PyCity& city, const std::string& method, const std::string& speed,
                    int uavs, const std::string& date, uint64_t seed, const py::dict& m,
                    const std::vector<double>& decision_ms) {
  ResultRow r;
  r.city = city.city->meta.city;
  r.synthetic = city.city->meta.synthetic;
  r.method = method;
  r.baseline = false;
  r.speed = speed;
  r.uavs = uavs;
  r.date = date;
  r.seed = seed;
  r.profit = m["profit"].cast<double>();
  r.sensing_profit = m["sensing_profit"].cast<double>();
  r.delivery_profit = m["delivery_profit"].cast<double>();
  r.energy_cost = m["energy_cost"].cast<double>();
  r.orders_total = m["orders_total"].cast<int>();
  r.orders_done = m["orders_done"].cast<int>();
  r.orders_late = m["orders_late"].cast<int>();
  r.orders_unserved = m["orders_unserved"].cast<int>();
  r.sensing_total = m["sensing_total"].cast<int>();
  r.sensing_done = m["sensing_done"].cast<int>();
  r.sensing_expired = m["sensing_expired"].cast<int>();
  r.energy_kj = m["energy_kj"].cast<double>();
  r.upper_bound = m["upper_bound"].cast<double>();
  r.forced_returns = m["forced_returns"].cast<int>();
  r.uavs_stranded = m["uavs_stranded"].cast<int>();
  r.decision_ms = decision_ms;
  r.decision_ms_p50 = Percentile(decision_ms, 50);
  r.decision_ms_p99 = Percentile(decision_ms, 99);
  return r;
}

// tsrl.evaluate's command in its out folder's manifest.
constexpr const char* kEvaluateCommand = "python: tsrl.evaluate";

// What tsrl.evaluate's methods are checked and played with, as `tsrl eval` would be called.
EvalOptions EvalOptionsOf(const PyCity& city, const Config& config,
                          const std::vector<std::string>& baselines, const std::string& models,
                          const std::string& low, const std::string& tuned,
                          const std::string& out) {
  EvalOptions opt;
  opt.data_dir = city.path;
  // The city the policy played, not the folder read again: the methods' episodes must be the
  // same days and wind as the policy's, whatever happened to the folder in between.
  opt.city = city.city;
  opt.weather = city.weather;
  opt.baselines = baselines;
  opt.models_dir = models;
  opt.low_dir = low;
  opt.tuned_dir = tuned;
  opt.config = config;
  opt.out_dir = out;
  opt.out_option = "out=";
  opt.run.command = kEvaluateCommand;
  return opt;
}

// RunEval on a thread of its own, so that Ctrl-C reaches it: Python's SIGINT handler only sets
// a flag for the main thread's next bytecode, which a long evaluation would not reach until its
// end. The flag is polled every 0.1 s and handed to tsrl's interrupt (util/interrupt.h); the
// evaluation stops at its next episode and KeyboardInterrupt is raised.
EvalResult RunEvalInterruptibly(const EvalOptions& opt) {
  py::gil_scoped_release release;
  auto run = std::async(std::launch::async, [&opt] { return RunEval(opt); });
  bool interrupted = false;
  while (run.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
    if (interrupted) continue;
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) {  // the KeyboardInterrupt is now pending
      interrupted = true;
      RequestInterrupt(SIGINT);
    }
  }
  if (!interrupted) return run.get();
  // Whatever the evaluation ended with (Interrupted, or a job's error that came first), the
  // interrupt is over for this process, and the user sees their KeyboardInterrupt.
  try {
    run.get();
  } catch (...) {
  }
  RequestInterrupt(0);
  py::gil_scoped_acquire gil;
  throw py::error_already_set();
}

// What the evaluation will check of its methods and of `out` ("": none given), before the
// Python policy plays its episodes.
void CheckEvaluate(const PyCity& city, const Config& config,
                   const std::vector<std::string>& baselines, const std::string& models,
                   const std::string& low, const std::string& tuned, const std::string& out) {
  CheckEvalInputs(EvalOptionsOf(city, config, baselines, models, low, tuned, out));
}

// `tsrl eval` over the named methods, with the Python policy's episodes (`policy_rows`: dicts
// of uavs, date, seed, metrics, decision_ms) summarised among them.
py::list Evaluate(const PyCity& city, const Config& config, const std::string& policy_name,
                  const py::list& policy_rows, const std::vector<std::string>& baselines,
                  const std::string& models, const std::string& low, const std::string& tuned,
                  const std::vector<int>& uavs, const std::vector<int64_t>& seeds,
                  const std::string& split, int days, const std::string& out, int threads) {
  EvalOptions opt = EvalOptionsOf(city, config, baselines, models, low, tuned, out);
  opt.uavs = uavs;
  opt.split = ParseSplit(split);
  opt.days = days;
  opt.seeds.clear();
  for (int64_t s : seeds) opt.seeds.push_back(static_cast<uint64_t>(s));
  opt.threads = threads;
  for (py::handle item : policy_rows) {
    auto d = py::reinterpret_borrow<py::dict>(item);
    opt.extra_rows.push_back(PolicyRow(city, policy_name, d["speed"].cast<std::string>(),
                                       d["uavs"].cast<int>(), d["date"].cast<std::string>(),
                                       d["seed"].cast<uint64_t>(), d["metrics"].cast<py::dict>(),
                                       d["decision_ms"].cast<std::vector<double>>()));
  }
  EvalResult result = RunEvalInterruptibly(opt);
  py::list rows;
  for (const auto& r : result.summary) rows.append(SummaryDict(r));
  return rows;
}

py::list Columns(std::span<const FeatureColumn> columns) {
  py::list out;
  for (const auto& c : columns) out.append(c.name);
  return out;
}

}  // namespace
}  // namespace tsrl::python

PYBIND11_MODULE(_tsrl, m) {
  using namespace tsrl;
  using namespace tsrl::python;
  m.doc() = "tsrl's simulator and evaluation (docs/python.md); use the package `tsrl`.";
  // InvalidAction is a UsageError: both are bad input, ValueError in Python.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const UsageError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const tsrl::RuntimeError& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    } catch (const Interrupted& e) {
      // A signal tsrl's own handlers took (in a host that installs them).
      PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
    }
  });

  m.attr("__version__") = std::string(TsrlVersion());
  m.attr("UAV_COLUMNS") = Columns(UavColumns());
  m.attr("TASK_COLUMNS") = Columns(TaskColumns());
  m.attr("GLOBAL_COLUMNS") = Columns(GlobalColumns());

  py::class_<Config>(m, "Config")
      .def("to_yaml", &ConfigToYaml)
      .def(
          "__getitem__",
          [](const Config& c, const std::string& key) { return ConfigValueText(c, key); },
          py::arg("key"))
      .def(
          "with_overrides",
          [](const Config& c, const std::vector<std::string>& sets) { return ApplySets(c, sets); },
          py::arg("overrides"))
      .def_static("keys", &ConfigKeys);
  m.def(
      "config",
      [](const std::vector<std::string>& files, const std::vector<std::string>& sets,
         const PyCity* city) {
        if (city) return LoadConfigOver(JoinPath(city->path, "config.yaml"), files, sets);
        return LoadConfig(files, sets);
      },
      py::arg("files"), py::arg("overrides"), py::arg("city") = nullptr);
  m.def("presets", [] {
    std::vector<std::string> names;
    for (const auto& p : EmbeddedPresets()) names.push_back(p.name);
    return names;
  });

  py::class_<PyCity>(m, "City")
      .def_readonly("path", &PyCity::path)
      .def_property_readonly("name", [](const PyCity& c) { return c.city->meta.city; })
      .def_property_readonly("synthetic", [](const PyCity& c) { return c.city->meta.synthetic; })
      .def_readonly("config", &PyCity::config)
      .def(
          "days",
          [](const PyCity& c, const std::string& split) {
            std::vector<std::string> out;
            for (Date d : c.city->DaysOf(ParseSplit(split))) out.push_back(FormatIsoDate(d));
            return out;
          },
          py::arg("split") = "train")
      .def("__repr__", [](const PyCity& c) {
        return "<tsrl.City " + c.city->meta.city + " at '" + c.path + "'>";
      });
  m.def("load_city", &LoadPyCity, py::arg("path"));

  py::class_<PyVectorEnv>(m, "VectorEnv")
      .def(py::init([](const PyCity& city, const Config& config, const std::string& split,
                       int num_envs, int64_t seed, const std::string& speed, const std::string& low,
                       const std::string& tuned, int threads,
                       const std::vector<std::pair<std::string, int64_t>>& episodes) {
             if (seed < 0) throw UsageError("seed must be >= 0");
             VectorEnvOptions o;
             o.split = ParseSplit(split);
             o.num_envs = num_envs;
             o.seed = static_cast<uint64_t>(seed);
             o.speed = speed;
             o.low_dir = low;
             o.tuned_dir = tuned;
             o.threads = threads;
             o.episodes = ParseEpisodes(episodes);
             return std::make_unique<PyVectorEnv>(city, config, std::move(o));
           }),
           py::arg("city"), py::arg("config"), py::arg("split"), py::arg("num_envs"),
           py::arg("seed"), py::arg("speed"), py::arg("low"), py::arg("tuned"), py::arg("threads"),
           py::arg("episodes"))
      .def("reset", &PyVectorEnv::Reset, py::arg("seed") = py::none())
      .def("step", &PyVectorEnv::Step, py::arg("actions"))
      .def("step_randomly", &PyVectorEnv::StepRandomly, py::arg("steps"), py::arg("seed") = 0)
      .def_property_readonly("step_seconds", &PyVectorEnv::step_seconds)
      .def_property_readonly("num_envs", &PyVectorEnv::num_envs)
      .def_property_readonly("num_uavs", &PyVectorEnv::num_uavs)
      .def_property_readonly("num_tasks", &PyVectorEnv::num_tasks);

  py::class_<PyHeuristic>(m, "Heuristic")
      .def(py::init<const std::string&, uint64_t>(), py::arg("name"), py::arg("seed") = 0)
      .def("__call__", &PyHeuristic::Decide, py::arg("obs"));

  m.def("evaluate", &Evaluate, py::arg("city"), py::arg("config"), py::arg("policy_name"),
        py::arg("policy_rows"), py::arg("baselines"), py::arg("models"), py::arg("low"),
        py::arg("tuned"), py::arg("uavs"), py::arg("seeds"), py::arg("split"), py::arg("days"),
        py::arg("out"), py::arg("threads"));
  m.def("check_evaluate", &CheckEvaluate, py::arg("city"), py::arg("config"), py::arg("baselines"),
        py::arg("models"), py::arg("low"), py::arg("tuned"), py::arg("out"));
  m.def("is_method_name", [](const std::string& name) {
    try {  // the registry's own matching: case, spaces, '-', '_', '/' and aliases
      (void)FindMethod(name);
      return true;
    } catch (const UsageError&) {
      return false;
    }
  });
  m.def("name_key", [](const std::string& name) { return NameKey(name); });
  m.def("methods", [] {
    std::vector<std::string> names;
    for (const auto& spec : Methods()) names.push_back(spec.name);
    return names;
  });
}
