// The config schema: every key, its type, its allowed values and where it lives in Config.
// Loading flattens each YAML document to dotted leaf keys (so an unknown key is reported with the
// file and line it came from), merges them in order, then parses every leaf into the struct.

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "core/config/config.h"
#include "core/config/presets.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr const char* kDefaultPreset = "hangzhou";

// What was wrong with a value; the loader prefixes where it came from and the key.
struct FieldError {
  std::string message;
};

struct Field {
  std::string key;
  std::string doc;
  std::function<void(Config&, const YAML::Node&)> parse;
  std::function<std::string(const Config&)> text;  // flow-style YAML
};

std::string Shown(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing";
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list of " + std::to_string(n.size());
  return "a map";
}

[[noreturn]] void Bad(const std::string& expected, const YAML::Node& n) {
  throw FieldError{"expected " + expected + ", got " + Shown(n)};
}

std::string RangeText(const char* what, double lo, double hi, bool lo_open) {
  // Integral bounds as integers (1000000000000, not 1e+12), others as the shortest text.
  auto f = [](double v) {
    return v == std::floor(v) && std::abs(v) < 1e15 ? std::to_string(static_cast<int64_t>(v))
                                                    : FormatDouble(v);
  };
  std::string base = std::string("a") + (what[0] == 'i' ? "n " : " ") + what;
  if (lo == -kInf && hi == kInf) return base;
  if (hi == kInf) return base + (lo_open ? " > " : " >= ") + f(lo);
  if (lo == -kInf) return base + " <= " + f(hi);
  return base + " in " + (lo_open ? "(" : "[") + f(lo) + ", " + f(hi) + "]";
}

double ParseReal(const YAML::Node& n, double lo, double hi, bool lo_open, const std::string& exp) {
  if (!n.IsScalar()) Bad(exp, n);
  auto v = ParseDouble(n.Scalar());
  if (!v || *v < lo || *v > hi || (lo_open && *v == lo)) Bad(exp, n);
  return *v;
}

int64_t ParseInteger(const YAML::Node& n, double lo, double hi, const std::string& exp) {
  if (!n.IsScalar()) Bad(exp, n);
  auto v = ParseInt(n.Scalar());
  if (!v || *v < lo || *v > hi) Bad(exp, n);
  return *v;
}

std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

template <class Get>
Field Real(const char* key, Get get, double lo, double hi, const char* doc, bool lo_open = false) {
  std::string exp = RangeText("number", lo, hi, lo_open);
  return {key, doc,
          [=](Config& c, const YAML::Node& n) { get(c) = ParseReal(n, lo, hi, lo_open, exp); },
          [=](const Config& c) { return FormatDouble(get(c)); }};
}

template <class Get>
Field Positive(const char* key, Get get, double hi, const char* doc) {
  return Real(key, get, 0, hi, doc, /*lo_open=*/true);
}

template <class Get>
Field Int(const char* key, Get get, double lo, double hi, const char* doc) {
  std::string exp = RangeText("integer", lo, hi, false);
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            get(c) = static_cast<std::remove_reference_t<decltype(get(c))>>(
                ParseInteger(n, lo, hi, exp));
          },
          [=](const Config& c) { return std::to_string(get(c)); }};
}

template <class Get>
Field Seed(const char* key, Get get, const char* doc) {
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            get(c) = static_cast<uint64_t>(ParseInteger(n, 0, 9.0e15, "an integer seed >= 0"));
          },
          [=](const Config& c) { return std::to_string(get(c)); }};
}

template <class Get>
Field Text(const char* key, Get get, const char* doc) {
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsScalar() || Trim(n.Scalar()).empty()) Bad("a non-empty string", n);
            get(c) = std::string(Trim(n.Scalar()));
          },
          [=](const Config& c) { return Quoted(get(c)); }};
}

template <class E, class Get>
Field Choice(const char* key, Get get, std::vector<std::pair<std::string, E>> options,
             const char* doc) {
  std::vector<std::string> names;
  for (auto& [name, value] : options) names.push_back(name);
  std::string exp = "one of: " + Join(names, ", ");
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsScalar()) Bad(exp, n);
            for (auto& [name, value] : options)
              if (ToLower(Trim(n.Scalar())) == name) {
                get(c) = value;
                return;
              }
            Bad(exp, n);
          },
          [=](const Config& c) {
            for (auto& [name, value] : options)
              if (get(c) == value) return name;
            return std::string("?");
          }};
}

template <class Get>
Field DateField(const char* key, Get get, const char* doc) {
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            std::optional<Date> d;
            if (n.IsScalar()) d = ParseIsoDate(n.Scalar());
            if (!d) Bad("a date YYYY-MM-DD", n);
            get(c) = *d;
          },
          [=](const Config& c) { return FormatIsoDate(get(c)); }};
}

template <class Get>
Field Clock(const char* key, Get get, const char* doc) {
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            std::optional<int> m;
            if (n.IsScalar()) m = ParseClock(n.Scalar());
            if (!m) Bad("a local time HH:MM", n);
            get(c) = *m;
          },
          [=](const Config& c) { return Quoted(FormatClock(get(c))); }};
}

template <size_t N, class Get>
Field IntArray(const char* key, Get get, double lo, double hi, const char* doc) {
  std::string exp = "a list of " + std::to_string(N) + " integers in [" + FormatDouble(lo) + ", " +
                    FormatDouble(hi) + "]";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsSequence() || n.size() != N) Bad(exp, n);
            auto& out = get(c);
            for (size_t i = 0; i < N; ++i)
              out[i] = static_cast<int>(ParseInteger(n[i], lo, hi, exp));
          },
          [=](const Config& c) {
            auto& a = get(c);
            std::vector<std::string> parts;
            for (int v : a) parts.push_back(std::to_string(v));
            return "[" + Join(parts, ", ") + "]";
          }};
}

// A non-empty list of numbers in [lo, hi].
template <class Get>
Field RealList(const char* key, Get get, double lo, double hi, const char* doc) {
  std::string exp =
      "a non-empty list of numbers in [" + FormatDouble(lo) + ", " + FormatDouble(hi) + "]";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsSequence() || n.size() == 0) Bad(exp, n);
            auto& out = get(c);
            out.clear();
            for (const auto& v : n) out.push_back(ParseReal(v, lo, hi, false, exp));
          },
          [=](const Config& c) {
            std::vector<std::string> parts;
            for (double v : get(c)) parts.push_back(FormatDouble(v));
            return "[" + Join(parts, ", ") + "]";
          }};
}

// A number >= 0, or `auto` (stored as an empty optional: the value is measured).
template <class Get>
Field AutoOrReal(const char* key, Get get, const char* doc) {
  std::string exp = "auto or a number >= 0";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (n.IsScalar() && ToLower(Trim(n.Scalar())) == "auto") {
              get(c).reset();
              return;
            }
            get(c) = ParseReal(n, 0, kInf, false, exp);
          },
          [=](const Config& c) { return get(c) ? FormatDouble(*get(c)) : std::string("auto"); }};
}

Field BboxField(const char* key, const char* doc) {
  std::string exp = "[lat_min, lat_max, lng_min, lng_max] in degrees";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsSequence() || n.size() != 4) Bad(exp, n);
            double v[4];
            for (int i = 0; i < 4; ++i) v[i] = ParseReal(n[i], -180, 180, false, exp);
            if (!(v[0] < v[1]) || !(v[2] < v[3]) || v[0] < -90 || v[1] > 90)
              throw FieldError{"expected " + exp +
                               " with lat_min < lat_max <= 90 and lng_min < lng_max"};
            c.city.bbox = {v[0], v[1], v[2], v[3]};
          },
          [=](const Config& c) {
            const Bbox& b = c.city.bbox;
            return "[" + FormatDouble(b.lat_min) + ", " + FormatDouble(b.lat_max) + ", " +
                   FormatDouble(b.lng_min) + ", " + FormatDouble(b.lng_max) + "]";
          }};
}

Field DepotField(const char* key, const char* doc) {
  std::string exp = "null (median of the accept GPS) or [lng, lat]";
  return {
      key, doc,
      [=](Config& c, const YAML::Node& n) {
        if (n.IsNull() || (n.IsSequence() && n.size() == 0)) {
          c.city.depot.reset();
          return;
        }
        if (!n.IsSequence() || n.size() != 2) Bad(exp, n);
        c.city.depot =
            LngLat{ParseReal(n[0], -180, 180, false, exp), ParseReal(n[1], -90, 90, false, exp)};
      },
      [=](const Config& c) {
        if (!c.city.depot) return std::string("null");
        return "[" + FormatDouble(c.city.depot->lng) + ", " + FormatDouble(c.city.depot->lat) + "]";
      }};
}

Field LevelsField(const char* key, const char* doc) {
  std::string exp = "a list of [rows, cols, slots] block sizes, integers >= 1";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsSequence() || n.size() == 0) Bad(exp, n);
            c.coverage.levels.clear();
            for (const auto& lv : n) {
              if (!lv.IsSequence() || lv.size() != 3) Bad(exp, lv);
              std::array<int, 3> b;
              for (int i = 0; i < 3; ++i) b[i] = static_cast<int>(ParseInteger(lv[i], 1, 1e6, exp));
              c.coverage.levels.push_back(b);
            }
          },
          [=](const Config& c) {
            std::vector<std::string> parts;
            for (auto& b : c.coverage.levels)
              parts.push_back("[" + std::to_string(b[0]) + ", " + std::to_string(b[1]) + ", " +
                              std::to_string(b[2]) + "]");
            return "[" + Join(parts, ", ") + "]";
          }};
}

// The key's name and an accessor that works on a Config and on a const Config.
#define TSRL_KEY(path) \
#path, [](auto& c) -> auto& { return c.path; }

template <class T>
Field Flag(const char* key, T get, const char* doc) {
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            std::string v = n.IsScalar() ? ToLower(Trim(n.Scalar())) : "";
            if (v == "true" || v == "yes" || v == "on")
              get(c) = true;
            else if (v == "false" || v == "no" || v == "off")
              get(c) = false;
            else
              Bad("true or false", n);
          },
          [=](const Config& c) { return std::string(get(c) ? "true" : "false"); }};
}

// The PPO block shared by both stages, under `prefix` (low.ppo, high.ppo).
template <class Get>
std::vector<Field> PpoFieldList(const std::string& prefix, Get get) {
  auto k = [&](const char* name) { return prefix + "." + name; };
  std::vector<Field> f;
  auto real = [&](const char* name, double lo, double hi, const char* doc, auto member) {
    std::string key = k(name);
    std::string exp = RangeText("number", lo, hi, false);
    f.push_back(
        {key, doc,
         [=](Config& c, const YAML::Node& n) { get(c).*member = ParseReal(n, lo, hi, false, exp); },
         [=](const Config& c) { return FormatDouble(get(c).*member); }});
  };
  auto integer = [&](const char* name, double lo, double hi, const char* doc, auto member) {
    std::string key = k(name);
    std::string exp = RangeText("integer", lo, hi, false);
    f.push_back({key, doc,
                 [=](Config& c, const YAML::Node& n) {
                   get(c).*member = static_cast<int>(ParseInteger(n, lo, hi, exp));
                 },
                 [=](const Config& c) { return std::to_string(get(c).*member); }});
  };
  auto flag = [&](const char* name, const char* doc, auto member) {
    f.push_back(Flag(
        k(name).c_str(), [=](auto& c) -> auto& { return get(c).*member; }, doc));
  };
  real("gamma", 0, 1, "discount per transition", &PpoConfig::gamma);
  real("gae_lambda", 0, 1, "GAE lambda", &PpoConfig::gae_lambda);
  real("clip", 0, 10, "clipped-surrogate epsilon", &PpoConfig::clip);
  real("lr", 0, 10, "Adam learning rate (actor and critic)", &PpoConfig::lr);
  flag("anneal_lr", "anneal the learning rate linearly to 0", &PpoConfig::anneal_lr);
  integer("rollout", 1, 1e8, "transitions per update", &PpoConfig::rollout);
  integer("minibatches", 1, 1e6, "minibatches per epoch", &PpoConfig::minibatches);
  integer("epochs", 1, 1000, "epochs over each rollout", &PpoConfig::epochs);
  real("ent_coef", 0, 100, "entropy bonus", &PpoConfig::ent_coef);
  real("vf_coef", 0, 100, "value loss weight", &PpoConfig::vf_coef);
  real("max_grad_norm", 0, 1e6, "global gradient-norm clip", &PpoConfig::max_grad_norm);
  flag("clip_value", "clip the value loss like the policy", &PpoConfig::clip_value);
  flag("normalize_rewards", "scale rewards by the running std of returns",
       &PpoConfig::normalize_rewards);
  return f;
}

std::vector<Field> Concat(std::initializer_list<std::vector<Field>> parts) {
  std::vector<Field> all;
  for (const auto& p : parts) all.insert(all.end(), p.begin(), p.end());
  return all;
}

const std::vector<Field>& Schema() {
  static const std::vector<Field> fields = Concat(
      {{
           // city
           Text(TSRL_KEY(city.name), "city label used in every table"),
           BboxField("city.bbox",
                     "region kept and simulated: [lat_min, lat_max, lng_min, lng_max]"),
           DateField(TSRL_KEY(city.start_date), "first day kept (also gives LaDe's missing year)"),
           DateField(TSRL_KEY(city.end_date), "last day kept"),
           Text(TSRL_KEY(city.timezone), "IANA time zone of all local times (Open-Meteo request)"),
           DepotField("city.depot", "depot [lng, lat]; null = median of accept GPS"),
           // data
           Int(TSRL_KEY(data.orders_per_day), 0, 1e7,
               "real data: per-day down-sampling cap (0 keeps all); synthetic: Poisson mean"),
           Positive(TSRL_KEY(data.avg_od_km), 1e4,
                    "synthetic generator's mean depot-to-stop distance"),
           IntArray<3>(TSRL_KEY(data.split), 0, 1e5, "train/val/test days, chronological"),
           Seed(TSRL_KEY(data.seed), "seed of down-sampling and of the synthetic city"),
           Int(TSRL_KEY(data.synthetic.clusters), 1, 1000, "destination clusters"),
           Positive(TSRL_KEY(data.synthetic.cluster_spread), 10, "cluster radius / avg_od_km"),
           Positive(TSRL_KEY(data.synthetic.delay_median_min), 1e4,
                    "courier delay median (log-normal)"),
           Real(TSRL_KEY(data.synthetic.delay_sigma), 0, 5, "courier delay log-normal sigma"),
           Real(TSRL_KEY(data.synthetic.depot_jitter), 0, 0.9,
                "depot offset from the bbox centre, fraction of the half-span"),
           // orders
           Real(TSRL_KEY(orders.min_window_min), 0, 1e5, "shortest delivery window (minutes)"),
           Real(TSRL_KEY(orders.max_window_min), 0, 1e5, "longest delivery window (minutes)"),
           // episode and time
           Clock(
               "episode.start", [](auto& c) -> auto& { return c.episode.start_min; },
               "episode start, local time"),
           Clock(
               "episode.end", [](auto& c) -> auto& { return c.episode.end_min; },
               "episode end, local time"),
           Positive(TSRL_KEY(sim.micro_step_min), 1440, "micro step (minutes)"),
           Int(TSRL_KEY(sim.K), 1, 1000, "micro steps per dispatcher decision"),
           // fleet
           Int(TSRL_KEY(uav.count), 1, 1000, "fleet size"),
           Positive(TSRL_KEY(uav.battery_kj), 1e9, "battery capacity (kJ)"),
           Real(TSRL_KEY(uav.reserve_fraction), 0, 0.99, "battery kept in reserve for the return"),
           Positive(TSRL_KEY(uav.max_speed_kmh), 1000, "maximum airspeed (km/h)"),
           Positive(TSRL_KEY(uav.charge_kw), 1e6, "charging power (kW); kJ/min = 60 x kW"),
           Real(TSRL_KEY(uav.ready_fraction), 0, 1, "battery a force-returned UAV charges to"),
           // sensing
           Int(TSRL_KEY(sensing.count), 0, 10000, "sensing tasks per episode"),
           Positive(TSRL_KEY(sensing.window_min_h), 1e3, "shortest task window (hours)"),
           Positive(TSRL_KEY(sensing.window_max_h), 1e3, "longest task window (hours)"),
           Real(TSRL_KEY(sensing.duration_min), 0, 1e3, "hover time at a task (minutes)"),
           // energy
           Choice<EnergyModelKind>(
               TSRL_KEY(energy.model),
               {{"paper", EnergyModelKind::kPaper}, {"rotary-wing", EnergyModelKind::kRotaryWing}},
               "paper: P = k1 g^2 + k2 a^3; rotary-wing: Zeng 2019 at airspeed"),
           Real(TSRL_KEY(energy.k1), 0, kInf, "paper model ground-speed coefficient (J min^2/m^2)"),
           Real(TSRL_KEY(energy.k2), 0, kInf, "paper model airspeed coefficient (J min^3/m^3)"),
           Positive(TSRL_KEY(energy.rotary.weight_n), 1e6, "aircraft weight W (N)"),
           Positive(TSRL_KEY(energy.rotary.air_density), 10, "air density rho (kg/m^3)"),
           Positive(TSRL_KEY(energy.rotary.rotor_radius_m), 100, "rotor radius R (m)"),
           Positive(TSRL_KEY(energy.rotary.disc_area_m2), 1e4, "rotor disc area A (m^2)"),
           Positive(TSRL_KEY(energy.rotary.blade_omega_rad_s), 1e5,
                    "blade angular velocity (rad/s)"),
           Positive(TSRL_KEY(energy.rotary.tip_speed_ms), 1e4, "blade tip speed U_tip (m/s)"),
           Positive(TSRL_KEY(energy.rotary.solidity), 1, "rotor solidity s"),
           Real(TSRL_KEY(energy.rotary.fuselage_drag_ratio), 0, 100, "fuselage drag ratio d0"),
           Real(TSRL_KEY(energy.rotary.induced_correction), 0, 10, "induced power correction k"),
           Real(TSRL_KEY(energy.rotary.profile_drag_coeff), 0, 1, "profile drag coefficient delta"),
           // objective
           Real(TSRL_KEY(objective.w_z), 0, kInf, "cents per unit of coverage phi"),
           Real(TSRL_KEY(objective.w_o), 0, kInf, "cents per completed order"),
           Real(TSRL_KEY(objective.w_e), 0, kInf, "cents per joule"),
           // coverage
           IntArray<2>(TSRL_KEY(coverage.grid), 1, 1e5, "coverage grid [rows, cols] over the bbox"),
           Positive(TSRL_KEY(coverage.slot_min), 1440, "coverage time slot (minutes)"),
           LevelsField("coverage.levels", "hierarchy levels: block sizes [rows, cols, slots]"),
           Real(TSRL_KEY(coverage.alpha), 0, 1, "weight of entropy vs amount in phi"),
           // rewards (training signals only)
           Real(TSRL_KEY(reward.timeout_penalty), 0, kInf,
                "penalty per order passing its deadline"),
           Real(TSRL_KEY(reward.lambda_shape), 0, kInf, "shaping weight per metre of progress"),
           // weather
           Text(TSRL_KEY(weather.base_url), "Open-Meteo archive base URL"),
           Positive(TSRL_KEY(weather.timeout_s), 3600,
                    "give up an HTTP attempt that connects or receives nothing for this long (s)"),
           Int(TSRL_KEY(weather.retries), 0, 100, "retries after a 5xx or network error"),
           Real(TSRL_KEY(weather.backoff_s), 0, 3600, "first retry delay (s), doubled each retry"),
           Int(TSRL_KEY(weather.max_gap_h), 0, 1000, "longest hourly gap filled by interpolation"),
           Seed(TSRL_KEY(weather.synthetic.seed), "seed of the synthetic wind series"),
           Positive(TSRL_KEY(weather.synthetic.weibull_shape), 100, "Weibull shape of wind speed"),
           Positive(TSRL_KEY(weather.synthetic.mean_speed_ms), 100,
                    "mean wind speed at 100 m (m/s)"),
           Real(TSRL_KEY(weather.synthetic.ar1), 0, 0.999, "hour-to-hour persistence"),
           Real(TSRL_KEY(weather.synthetic.diurnal_amplitude), 0, 0.9, "relative diurnal swing"),
           Real(TSRL_KEY(weather.synthetic.direction_step_deg), 0, 180,
                "hourly direction wander (deg)"),
           // velocity controller
           Real(TSRL_KEY(low.plan_speed_fraction), 0.01, 1,
                "learned controller: planning airspeed / v_max for feasibility"),
           Real(TSRL_KEY(low.min_speed_fraction), 0, 1,
                "learned controller: lowest airspeed / v_max"),
           Choice<PlanSpeedMode>(
               TSRL_KEY(low.plan_speed_mode),
               {{"range", PlanSpeedMode::kRange}, {"fixed", PlanSpeedMode::kFixed}},
               "range: routes a full battery covers at v_max are planned at v_max; fixed: all at "
               "plan_speed_fraction"),
           Real(TSRL_KEY(low.plan_ground_floor_fraction), 0, 1,
                "planning raises the airspeed into headwinds to keep this ground speed / v_max"),
           Flag(
               "low.safety_cap", [](auto& c) -> auto& { return c.low.safety_cap; },
               "cap the learned airspeed at the planning airspeed while v_max is unaffordable"),
           Real(TSRL_KEY(low.fixed_speed_fraction), 0.01, 1,
                "`fixed` controller: constant airspeed / v_max"),
           Int(TSRL_KEY(low.hidden), 8, 4096, "hidden width of the actor and critic MLPs"),
           Choice<LowRewardProfile>(
               TSRL_KEY(low.reward.profile),
               {{"profit", LowRewardProfile::kProfit},
                {"energy-saver", LowRewardProfile::kEnergySaver}},
               "profit: J's own prices and the measured value of a UAV-minute; energy-saver: the "
               "low.reward.* prices below"),
           AutoOrReal(TSRL_KEY(low.reward.minute_value),
                      "profit profile: cents per UAV-minute (away, or charging for its energy); "
                      "auto = measured on train days"),
           Real(TSRL_KEY(low.reward.progress_per_km), 0, kInf,
                "reward per km flown toward waypoints"),
           Real(TSRL_KEY(low.reward.energy_per_kj), 0, kInf, "cost per kJ drawn"),
           Real(TSRL_KEY(low.reward.time_per_min), 0, kInf, "cost per minute away from the depot"),
           Real(TSRL_KEY(low.reward.queue_time_per_min), 0, kInf,
                "extra cost per minute away, per pending order per UAV of the fleet"),
           Real(TSRL_KEY(low.reward.late_per_min), 0, kInf,
                "cost per minute a carried order is late"),
           Real(TSRL_KEY(low.reward.delivery_bonus), 0, kInf, "reward per delivery"),
           Real(TSRL_KEY(low.reward.sensing_bonus), 0, kInf, "reward per sensing task done"),
           Real(TSRL_KEY(low.reward.landing_bonus), 0, kInf, "reward on landing at the depot"),
           Real(TSRL_KEY(low.reward.forced_return_penalty), 0, kInf, "cost of a forced return"),
           Real(TSRL_KEY(low.reward.stranded_penalty), 0, kInf, "cost of running out of battery"),
           Real(TSRL_KEY(low.reward.deficit_per_kj), 0, kInf,
                "cost per kJ the battery is behind the plan, per step"),
           Int(TSRL_KEY(low.train.total_steps), 1, 1e12, "UAV transitions to train on (--steps)"),
           Int(TSRL_KEY(low.train.num_envs), 1, 256, "environments stepped together"),
           Seed(TSRL_KEY(low.train.seed), "training seed (--seed)"),
           Text(TSRL_KEY(low.train.dispatcher), "scripted dispatcher producing the legs"),
           Int(TSRL_KEY(low.train.eval_every), 1, 1e9,
               "updates between validations (model selection)"),
           Int(TSRL_KEY(low.train.val_days), 0, 1000,
               "validation days used for model selection (0 = all)"),
           Int(TSRL_KEY(low.train.val_seeds), 1, 1000,
               "episode seeds per validation day (the same episodes for every candidate)"),
           Int(TSRL_KEY(low.train.checkpoint_every), 1, 1e9, "updates between checkpoints"),
           Real(TSRL_KEY(low.train.init_log_std), -10, 5, "initial log std of the Gaussian policy"),
           Choice<LowInit>(
               TSRL_KEY(low.train.init),
               {{"best-constant", LowInit::kBestConstant}, {"center", LowInit::kCenter}},
               "best-constant: start at the init_fractions value with the best J on "
               "validation; center: the middle of the action range"),
           Choice<SelectRule>(
               TSRL_KEY(low.train.select),
               {{"significant", SelectRule::kSignificant}, {"mean", SelectRule::kMean}},
               "model selection keeps a candidate when its paired interval is "
               "above the kept policy (significant) or its mean is (mean)"),
           RealList(TSRL_KEY(low.train.init_fractions), 0.01, 1,
                    "constant airspeed fractions tried for the best-constant start"),
           Flag(TSRL_KEY(low.train.plan_at_init),
                "with the best-constant start, plan routes at that fraction instead of "
                "low.plan_speed_fraction (the start then flies exactly as the constant does)"),
       },
       PpoFieldList(
           "low.ppo", [](auto& c) -> auto& { return c.low.ppo; }),
       {
           Int(TSRL_KEY(high.embed), 8, 4096, "embedding width of the dispatcher's encoders"),
           Int(TSRL_KEY(high.hidden), 8, 4096, "hidden width of the encoders"),
           Int(TSRL_KEY(high.head_hidden), 8, 4096, "hidden width of the heads and the critic"),
           Int(TSRL_KEY(high.heads), 1, 64, "attention heads (must divide embed)"),
           Int(TSRL_KEY(high.train.total_steps), 1, 1e12,
               "dispatcher decisions to train on (--steps)"),
           Int(TSRL_KEY(high.train.num_envs), 1, 256, "environments stepped together"),
           Seed(TSRL_KEY(high.train.seed), "training seed (--seed)"),
           Int(TSRL_KEY(high.train.eval_every), 1, 1e9,
               "updates between validations (model selection)"),
           Int(TSRL_KEY(high.train.val_days), 0, 1000,
               "validation days used for model selection (0 = all)"),
           Int(TSRL_KEY(high.train.val_seeds), 1, 1000,
               "episode seeds per validation day (the same episodes for every candidate)"),
           Int(TSRL_KEY(high.train.checkpoint_every), 1, 1e9, "updates between checkpoints"),
           Choice<HighInit>(TSRL_KEY(high.train.init),
                            {{"sfg", HighInit::kSfg}, {"random", HighInit::kRandom}},
                            "sfg: clone the sensing-first greedy dispatcher before PPO; random: "
                            "plain PPO"),
           Choice<SelectRule>(
               TSRL_KEY(high.train.select),
               {{"significant", SelectRule::kSignificant}, {"mean", SelectRule::kMean}},
               "model selection keeps a candidate when its paired interval is "
               "above the kept policy (significant) or its mean is (mean)"),
           Int(TSRL_KEY(high.train.bc_decisions), 1, 1e9,
               "decisions of the cloned dispatcher to learn from (init = sfg)"),
           Int(TSRL_KEY(high.train.bc_epochs), 1, 1000, "passes over them"),
           Choice<DayEnd>(TSRL_KEY(high.train.day_end),
                          {{"terminal", DayEnd::kTerminal}, {"bootstrap", DayEnd::kBootstrap}},
                          "the critic's target at the day's end: 0 (terminal) or the critic "
                          "at the last observation (bootstrap, a time limit)"),
       },
       PpoFieldList(
           "high.ppo", [](auto& c) -> auto& { return c.high.ppo; })});
  return fields;
}

#undef TSRL_KEY

const Field* FindField(const std::string& key) {
  for (const auto& f : Schema())
    if (f.key == key) return &f;
  return nullptr;
}

bool IsSection(const std::string& prefix) {
  for (const auto& f : Schema())
    if (f.key.size() > prefix.size() && f.key.compare(0, prefix.size(), prefix) == 0 &&
        f.key[prefix.size()] == '.')
      return true;
  return false;
}

std::string Suggest(const std::string& key) {
  std::string best;
  int best_d = 1 << 30;
  for (const auto& f : Schema()) {
    int d = EditDistance(key, f.key);
    if (d < best_d) best_d = d, best = f.key;
  }
  std::string msg;
  if (best_d <= std::max<int>(2, key.size() / 3)) msg = "; did you mean '" + best + "'?";
  // List the keys of the deepest existing section.
  std::string section = key;
  while (true) {
    size_t dot = section.rfind('.');
    if (dot == std::string::npos) {
      section.clear();
      break;
    }
    section = section.substr(0, dot);
    if (IsSection(section)) break;
  }
  std::vector<std::string> list;  // in schema order
  for (const auto& f : Schema()) {
    if (!section.empty() && f.key.compare(0, section.size() + 1, section + ".") != 0) continue;
    std::string rest = section.empty() ? f.key : f.key.substr(section.size() + 1);
    size_t dot = rest.find('.');
    std::string child = dot == std::string::npos ? rest : rest.substr(0, dot) + ".*";
    if (std::find(list.begin(), list.end(), child) == list.end()) list.push_back(child);
  }
  msg += " (keys " +
         (section.empty() ? std::string("at the top level") : "under '" + section + "'") + ": " +
         Join(list, ", ") + ")";
  return msg;
}

struct Leaf {
  YAML::Node value;
  std::string origin;  // "file:line" or "--set k=v"
};
using FlatConfig = std::map<std::string, Leaf>;

void Flatten(const YAML::Node& node, const std::string& prefix, const std::string& file,
             FlatConfig* out) {
  if (!node.IsMap()) {
    std::string where = file + ":" + std::to_string(node.Mark().line + 1);
    if (prefix.empty()) throw UsageError(where + ": a config file must be a map of keys");
    throw UsageError(where + ": '" + prefix + "' is a section" + Suggest(prefix + ".x") +
                     ", not a value");
  }
  for (auto it = node.begin(); it != node.end(); ++it) {
    std::string name = it->first.Scalar();
    std::string key = prefix.empty() ? name : prefix + "." + name;
    std::string where = file + ":" + std::to_string(it->first.Mark().line + 1);
    if (FindField(key)) {
      (*out)[key] = Leaf{it->second, where};
    } else if (IsSection(key)) {
      Flatten(it->second, key, file, out);
    } else {
      throw UsageError(where + ": unknown key '" + key + "'" + Suggest(key));
    }
  }
}

void MergeDocument(const std::string& text, const std::string& name, FlatConfig* flat) {
  YAML::Node doc;
  try {
    doc = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw UsageError(name + ":" + std::to_string(e.mark.line + 1) + ": invalid YAML: " + e.msg);
  }
  if (doc.IsNull()) return;  // an empty file changes nothing
  Flatten(doc, "", name, flat);
}

void MergeFile(const std::string& file, FlatConfig* flat) {
  if (FileExists(file)) {
    MergeDocument(ReadFile(file), file, flat);
    return;
  }
  std::string stem = file;
  if (stem.size() > 5 && stem.substr(stem.size() - 5) == ".yaml") stem.resize(stem.size() - 5);
  if (const char* preset = FindEmbeddedPreset(stem)) {
    MergeDocument(preset, "preset " + stem, flat);
    return;
  }
  std::vector<std::string> names;
  for (const auto& p : EmbeddedPresets()) names.push_back(p.name);
  throw UsageError("config file '" + file + "' not found (embedded presets: " + Join(names, ", ") +
                   ")");
}

void ApplySet(const std::string& assignment, FlatConfig* flat) {
  std::string origin = "--set " + assignment;
  size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) throw UsageError(origin + ": expected dotted.key=value");
  std::string key(Trim(assignment.substr(0, eq)));
  std::string value = assignment.substr(eq + 1);
  if (!FindField(key)) {
    if (IsSection(key))
      throw UsageError(origin + ": '" + key + "' is a section" + Suggest(key + ".x") +
                       "; set one key at a time");
    throw UsageError(origin + ": unknown key '" + key + "'" + Suggest(key));
  }
  YAML::Node node;
  try {
    node = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw UsageError(origin + ": value is not a YAML scalar or flow value: " + e.msg);
  }
  (*flat)[key] = Leaf{node, origin};
}

void Check(bool ok, const std::string& message) {
  if (!ok) throw UsageError("config: " + message);
}

// Rules that involve more than one key.
void Validate(const Config& c) {
  Check(c.city.end_date >= c.city.start_date, "city.end_date is before city.start_date");
  Check(c.episode.end_min > c.episode.start_min, "episode.end must be after episode.start");
  Check(c.orders.min_window_min <= c.orders.max_window_min,
        "orders.min_window_min exceeds orders.max_window_min");
  Check(c.sensing.window_min_h <= c.sensing.window_max_h,
        "sensing.window_min_h exceeds sensing.window_max_h");
  Check(c.data.split[0] + c.data.split[1] + c.data.split[2] > 0, "data.split sums to zero");
  double episode_min = c.episode.end_min - c.episode.start_min;
  double slots = episode_min / c.coverage.slot_min;
  Check(std::abs(slots - std::round(slots)) < 1e-9,
        "coverage.slot_min (" + FormatDouble(c.coverage.slot_min) +
            ") must divide the episode length (" + FormatDouble(episode_min) + " min)");
  int dims[3] = {c.coverage.grid[0], c.coverage.grid[1], static_cast<int>(std::round(slots))};
  const char* names[3] = {"rows", "cols", "slots"};
  for (size_t k = 0; k < c.coverage.levels.size(); ++k)
    for (int d = 0; d < 3; ++d)
      Check(dims[d] % c.coverage.levels[k][d] == 0,
            "coverage.levels[" + std::to_string(k) + "] block " + names[d] + " " +
                std::to_string(c.coverage.levels[k][d]) + " does not divide " + names[d] + " " +
                std::to_string(dims[d]));
  Check(c.high.embed % c.high.heads == 0, "high.heads must divide high.embed");
  Check(c.coverage.levels[0] == (std::array<int, 3>{1, 1, 1}),
        "coverage.levels[0] must be the finest level [1, 1, 1]");
}

Config Resolve(const FlatConfig& flat) {
  Config config;
  for (const auto& field : Schema()) {
    auto it = flat.find(field.key);
    if (it == flat.end()) throw UsageError("config: key '" + field.key + "' has no value");
    try {
      field.parse(config, it->second.value);
    } catch (const FieldError& e) {
      throw UsageError(it->second.origin + ": key '" + field.key + "': " + e.message);
    }
  }
  Validate(config);
  return config;
}

}  // namespace

const char* FindEmbeddedPreset(const std::string& name) {
  for (const auto& p : EmbeddedPresets())
    if (name == p.name) return p.yaml;
  return nullptr;
}

Config LoadConfig(const std::vector<std::string>& files, const std::vector<std::string>& sets) {
  FlatConfig flat;
  MergeDocument(FindEmbeddedPreset(kDefaultPreset), std::string("preset ") + kDefaultPreset, &flat);
  for (const auto& f : files) MergeFile(f, &flat);
  for (const auto& s : sets) ApplySet(s, &flat);
  return Resolve(flat);
}

Config LoadConfigOver(const std::string& base_file, const std::vector<std::string>& files,
                      const std::vector<std::string>& sets) {
  FlatConfig flat;
  MergeDocument(FindEmbeddedPreset(kDefaultPreset), std::string("preset ") + kDefaultPreset, &flat);
  MergeFile(base_file, &flat);
  for (const auto& f : files) MergeFile(f, &flat);
  for (const auto& s : sets) ApplySet(s, &flat);
  return Resolve(flat);
}

Config ApplySets(const Config& config, const std::vector<std::string>& sets) {
  FlatConfig flat;
  MergeDocument(ConfigToYaml(config), "the resolved config", &flat);
  for (const auto& s : sets) ApplySet(s, &flat);
  return Resolve(flat);
}

std::string ConfigToYaml(const Config& config) {
  std::string out;
  std::vector<std::string> open;  // currently open sections
  for (const auto& field : Schema()) {
    std::vector<std::string> parts = Split(field.key, '.');
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common])
      ++common;
    open.resize(common);
    for (size_t i = common; i + 1 < parts.size(); ++i) {
      out += std::string(2 * i, ' ') + parts[i] + ":\n";
      open.push_back(parts[i]);
    }
    out +=
        std::string(2 * (parts.size() - 1), ' ') + parts.back() + ": " + field.text(config) + "\n";
  }
  return out;
}

std::vector<std::string> ConfigKeys() {
  std::vector<std::string> keys;
  for (const auto& f : Schema()) keys.push_back(f.key);
  return keys;
}

std::string ConfigValueText(const Config& config, const std::string& key) {
  const Field* f = FindField(key);
  if (!f) throw UsageError("unknown key '" + key + "'" + Suggest(key));
  return f->text(config);
}

int64_t ParseIntegerAs(const std::string& key, const std::string& text, const std::string& origin) {
  const Field* f = FindField(key);
  if (!f) throw UsageError("unknown key '" + key + "'" + Suggest(key));
  Config scratch;
  try {
    f->parse(scratch, YAML::Node(std::string(Trim(text))));
  } catch (const FieldError& e) {
    throw UsageError(origin + ": '" + text + "' (as " + key + "): " + e.message);
  }
  return std::stoll(f->text(scratch));
}

int64_t ParseIntegerIn(const std::string& text, int64_t lo, int64_t hi, const std::string& origin) {
  std::string exp = RangeText("integer", double(lo), double(hi), false);
  try {
    return ParseInteger(YAML::Node(std::string(Trim(text))), double(lo), double(hi), exp);
  } catch (const FieldError& e) {
    throw UsageError(origin + ": " + e.message);
  }
}

}  // namespace tsrl
