// The Python module `tsrl._tsrl` (docs/python.md): the torch-free core as a batched environment,
// the heuristics on an observation, and `tsrl eval` with a Python policy's episodes. Thin: the
// work is lib/core's (gym/vector_env.h, eval/eval.h); this file converts between numpy and C++
// and turns the core's errors into Python's (UsageError -> ValueError, with the same message).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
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
#include "core/util/rng.h"
#include "core/util/strings.h"
#include "core/weather/weather.h"

namespace py = pybind11;

namespace tsrl::python {
namespace {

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
                     "`tsrl preprocess` or `tsrl preprocess --synthetic`");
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
  d["profit"] = m.profit;
  d["sensing_profit"] = m.sensing_profit;
  d["delivery_profit"] = m.delivery_profit;
  d["energy_cost"] = m.energy_cost;
  d["phi"] = m.phi;
  d["orders_total"] = m.orders_total;
  d["orders_done"] = m.orders_done;
  d["orders_late"] = m.orders_late;
  d["orders_timed_out"] = m.orders_timed_out;
  d["orders_unserved"] = m.orders_unserved();
  d["sensing_total"] = m.sensing_total;
  d["sensing_done"] = m.sensing_done;
  d["sensing_expired"] = m.sensing_expired();
  d["energy_kj"] = m.energy_j / 1000;
  d["upper_bound"] = m.upper_bound;
  d["forced_returns"] = m.forced_returns;
  d["uavs_stranded"] = m.uavs_stranded;
  return d;
}

// The batched environment with its numpy buffers, which every step overwrites in place.
class PyVectorEnv {
 public:
  PyVectorEnv(const PyCity& city, const Config& config, VectorEnvOptions options) {
    auto source = std::make_shared<ScenarioSource>(config, city.city, city.weather);
    env_ = std::make_unique<VectorDispatchEnv>(source, config, std::move(options));
    const py::ssize_t n = env_->num_envs(), u = env_->num_uavs(), t = env_->num_tasks();
    uav_ = py::array_t<float>({n, u, py::ssize_t(DispatchObservation::kUavFeatures)});
    task_ = py::array_t<float>({n, t, py::ssize_t(DispatchObservation::kTaskFeatures)});
    global_ = py::array_t<float>({n, py::ssize_t(DispatchObservation::kGlobalFeatures)});
    uav_mask_ = py::array_t<bool>({n, u});
    task_mask_ = py::array_t<bool>({n, t});
    pair_mask_ = py::array_t<bool>({n, u, t + 1});
    carrying_ = py::array_t<bool>({n, u});
    added_ = py::array_t<float>({n, u, t});
    distance_ = py::array_t<float>({n, u, t});
    buffers_.uav = uav_.mutable_data();
    buffers_.task = task_.mutable_data();
    buffers_.global = global_.mutable_data();
    buffers_.uav_mask = reinterpret_cast<uint8_t*>(uav_mask_.mutable_data());
    buffers_.task_mask = reinterpret_cast<uint8_t*>(task_mask_.mutable_data());
    buffers_.pair_mask = reinterpret_cast<uint8_t*>(pair_mask_.mutable_data());
    buffers_.carrying = reinterpret_cast<uint8_t*>(carrying_.mutable_data());
    buffers_.added_distance_m = added_.mutable_data();
    buffers_.distance_m = distance_.mutable_data();
    NewPerEnvArrays();
    actions_.resize(n);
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
      env_->Step(actions_, buffers_);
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
    py::dict obs;
    obs["uav"] = uav_;
    obs["task"] = task_;
    obs["global"] = global_;
    obs["uav_mask"] = uav_mask_;
    obs["task_mask"] = task_mask_;
    obs["pair_mask"] = pair_mask_;
    obs["added_distance_m"] = added_;
    obs["distance_m"] = distance_;
    obs["carrying"] = carrying_;
    return obs;
  }

  py::dict Info() const {
    py::dict info;
    info["reward_timeout"] = timeout_;
    info["reward_shape"] = shape_;
    info["profit"] = profit_;
    info["sensing_profit"] = sensing_;
    info["delivery_profit"] = delivery_;
    info["energy_cost"] = energy_;
    info["time_min"] = time_;
    info["micro_step"] = step_;
    info["day"] = day_;
    info["episode_seed"] = seed_;
    py::list finished;
    for (const auto& f : env_->finished()) {
      py::dict d = MetricsDict(f.metrics);
      d["env"] = f.env;
      d["date"] = FormatIsoDate(f.key.date);
      d["seed"] = f.key.seed;
      finished.append(d);
    }
    info["final"] = finished;
    return info;
  }

  MacroAction ParsePair(const py::handle& item, size_t e) const {
    auto fail = [&](const std::string& why) {
      return InvalidAction("env " + std::to_string(e) + ": action " +
                           py::repr(item).cast<std::string>() + " " + why +
                           "; no environment was changed");
    };
    if (!py::isinstance<py::sequence>(item) || py::isinstance<py::str>(item))
      throw fail("is not a (uav, task) pair");
    auto seq = py::reinterpret_borrow<py::sequence>(item);
    if (seq.size() != 2) throw fail("is not a (uav, task) pair");
    MacroAction a;
    int* fields[2] = {&a.uav, &a.task};
    for (size_t k = 0; k < 2; ++k) {
      py::object v = seq[k];
      if (py::isinstance<py::bool_>(v) || py::isinstance<py::float_>(v) ||
          !py::hasattr(v, "__index__"))
        throw fail("has a non-integer entry");
      int64_t x = 0;
      try {
        x = v.attr("__index__")().cast<int64_t>();
      } catch (const py::error_already_set&) {
        throw fail("has a non-integer entry");
      } catch (const py::cast_error&) {  // beyond int64
        throw fail("has an index out of range");
      }
      if (x < -1 || x > 1'000'000'000) throw fail("has an index out of range");
      *fields[k] = static_cast<int>(x);
    }
    return a;
  }

  // An integer array of shape (num_envs, 2): one decision per environment. Or a sequence of
  // num_envs items, each a (uav, task) pair or a sequence of them (several decisions, in order).
  void ParseActions(const py::handle& actions) {
    const size_t n = env_->num_envs();
    for (auto& list : actions_) list.clear();
    if (py::isinstance<py::array>(actions)) {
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
        if (uav < -1 || uav > 1'000'000'000 || task < -1 || task > 1'000'000'000)
          throw InvalidAction("env " + std::to_string(e) + ": action (" + std::to_string(uav) +
                              ", " + std::to_string(task) +
                              ") has an index out of range; no environment was changed");
        actions_[e].push_back({static_cast<int>(uav), static_cast<int>(task)});
      }
      return;
    }
    if (!py::isinstance<py::sequence>(actions) || py::isinstance<py::str>(actions))
      throw InvalidAction("actions must be an integer array of shape (" + std::to_string(n) +
                          ", 2) or a list of one entry per environment");
    auto seq = py::reinterpret_borrow<py::sequence>(actions);
    if (seq.size() != n)
      throw InvalidAction("step needs one action per environment: " + std::to_string(n) +
                          " environments, " + std::to_string(seq.size()) + " actions");
    for (size_t e = 0; e < n; ++e) {
      py::object item = seq[e];
      if (IsPair(item)) {
        actions_[e].push_back(ParsePair(item, e));
      } else if (py::isinstance<py::sequence>(item) && !py::isinstance<py::str>(item)) {
        for (py::handle pair : item) actions_[e].push_back(ParsePair(pair, e));
      } else {
        throw InvalidAction("env " + std::to_string(e) + ": action " +
                            py::repr(item).cast<std::string>() +
                            " is neither a (uav, task) pair nor a list of them");
      }
    }
  }

  // (3, 7) rather than [(3, 7), (4, -1)]: two integers.
  static bool IsPair(const py::handle& item) {
    if (!py::isinstance<py::sequence>(item) || py::isinstance<py::str>(item)) return false;
    auto seq = py::reinterpret_borrow<py::sequence>(item);
    if (seq.size() != 2) return false;
    for (size_t k = 0; k < 2; ++k)
      if (py::isinstance<py::sequence>(seq[k])) return false;
    return true;
  }

  std::unique_ptr<VectorDispatchEnv> env_;
  VectorEnvBuffers buffers_;
  std::vector<std::vector<MacroAction>> actions_;
  py::array_t<float> uav_, task_, global_, added_, distance_;
  py::array_t<bool> uav_mask_, task_mask_, pair_mask_, carrying_, terminated_, truncated_;
  py::array_t<double> reward_, timeout_, shape_, profit_, sensing_, delivery_, energy_, time_;
  py::array_t<int32_t> step_, day_;
  py::array_t<int64_t> seed_;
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
    auto get = [&](const char* key) {
      if (!obs.contains(key)) throw UsageError(std::string("heuristic: obs has no '") + key + "'");
      return py::array::ensure(obs[key]);
    };
    auto uav_mask =
        py::array_t<uint8_t, py::array::c_style | py::array::forcecast>(get("uav_mask"));
    auto task_mask =
        py::array_t<uint8_t, py::array::c_style | py::array::forcecast>(get("task_mask"));
    auto pair_mask =
        py::array_t<uint8_t, py::array::c_style | py::array::forcecast>(get("pair_mask"));
    auto carrying =
        py::array_t<uint8_t, py::array::c_style | py::array::forcecast>(get("carrying"));
    auto added =
        py::array_t<float, py::array::c_style | py::array::forcecast>(get("added_distance_m"));
    auto distance =
        py::array_t<float, py::array::c_style | py::array::forcecast>(get("distance_m"));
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
  d["city"] = r.city;
  d["synthetic"] = r.synthetic;
  d["method"] = r.method;
  d["baseline"] = r.baseline;
  d["uavs"] = r.uavs;
  d["profit_mean"] = r.profit_mean;
  d["profit_std"] = r.profit_std;
  py::object none = py::none();
  d["delta_vs_best_baseline"] = r.has_delta ? py::float_(r.delta_vs_best_baseline) : none;
  d["delta_ci_low"] = r.has_delta ? py::float_(r.delta_ci_low) : none;
  d["delta_ci_high"] = r.has_delta ? py::float_(r.delta_ci_high) : none;
  d["delta_significant"] = r.has_delta ? py::bool_(r.delta_significant) : none;
  d["p_improve"] = r.has_delta ? py::float_(r.p_improve) : none;
  d["p_improve_low"] = r.has_delta ? py::float_(r.p_improve_low) : none;
  d["p_improve_high"] = r.has_delta ? py::float_(r.p_improve_high) : none;
  d["decision_ms"] = r.decision_ms;
  d["profit_over_ub"] = r.profit_over_ub;
  d["profit_iqm"] = r.profit_iqm;
  d["runs"] = r.runs;
  d["days"] = r.days;
  d["seeds"] = r.seeds;
  return d;
}

// One episode a Python policy played, as results.csv's row.
ResultRow PolicyRow(const PyCity& city, const std::string& method, int uavs,
                    const std::string& date, uint64_t seed, const py::dict& m,
                    const std::vector<double>& decision_ms) {
  ResultRow r;
  r.city = city.city->meta.city;
  r.synthetic = city.city->meta.synthetic;
  r.method = method;
  r.baseline = false;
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

// `tsrl eval` over the named methods, with the Python policy's episodes (`policy_rows`: dicts
// of uavs, date, seed, metrics, decision_ms) summarised among them.
py::list Evaluate(const PyCity& city, const Config& config, const std::string& policy_name,
                  const py::list& policy_rows, const std::vector<std::string>& baselines,
                  const std::string& models, const std::string& low, const std::string& tuned,
                  const std::vector<int>& uavs, const std::vector<int64_t>& seeds,
                  const std::string& split, int days, const std::string& out, int threads) {
  EvalOptions opt;
  opt.data_dir = city.path;
  opt.baselines = baselines;
  opt.models_dir = models;
  opt.low_dir = low;
  opt.tuned_dir = tuned;
  opt.uavs = uavs;
  opt.split = ParseSplit(split);
  opt.days = days;
  opt.seeds.clear();
  for (int64_t s : seeds) opt.seeds.push_back(static_cast<uint64_t>(s));
  opt.out_dir = out;
  opt.threads = threads;
  opt.config = config;
  opt.run.command = "python: tsrl.evaluate";
  for (py::handle item : policy_rows) {
    auto d = py::reinterpret_borrow<py::dict>(item);
    opt.extra_rows.push_back(PolicyRow(city, policy_name, d["uavs"].cast<int>(),
                                       d["date"].cast<std::string>(), d["seed"].cast<uint64_t>(),
                                       d["metrics"].cast<py::dict>(),
                                       d["decision_ms"].cast<std::vector<double>>()));
  }
  EvalResult result;
  {
    py::gil_scoped_release release;
    result = RunEval(opt);
  }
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
  m.def("methods", [] {
    std::vector<std::string> names;
    for (const auto& spec : Methods()) names.push_back(spec.name);
    return names;
  });
}
