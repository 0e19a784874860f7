#pragma once
// The typed configuration every command reads. Values come from the presets in
// experiments/configs (embedded in the binary; hangzhou.yaml is the default), then from
// `--config FILE.yaml`, then from `--set dotted.key=value` (later wins). Past loading, code reads
// these structs, never raw YAML. The schema (keys, types, ranges, docs) is in schema.cpp.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/util/civil_time.h"
#include "core/util/geo.h"

namespace tsrl {

struct Bbox {
  double lat_min = 0, lat_max = 0, lng_min = 0, lng_max = 0;
  bool Contains(LngLat p) const {
    return p.lat >= lat_min && p.lat <= lat_max && p.lng >= lng_min && p.lng <= lng_max;
  }
  LngLat Centre() const { return {(lng_min + lng_max) / 2, (lat_min + lat_max) / 2}; }
};

struct CityConfig {
  std::string name;
  Bbox bbox;
  Date start_date, end_date;
  std::string timezone;
  std::optional<LngLat> depot;  // overrides the median of the accept GPS
};

// Parameters of the synthetic LaDe-format generator (docs/deviations.md §1.9).
struct SyntheticOrdersConfig {
  int clusters = 0;
  double cluster_spread = 0;  // cluster radius as a fraction of avg_od_km
  double delay_median_min = 0;
  double delay_sigma = 0;
  double depot_jitter = 0;  // depot offset from the bbox centre, fraction of the half-span
};

struct DataConfig {
  int orders_per_day = 0;      // 0 keeps every real order; Poisson mean for synthetic days
  double avg_od_km = 0;        // synthetic generator target
  std::array<int, 3> split{};  // train/val/test days, chronological
  uint64_t seed = 0;
  SyntheticOrdersConfig synthetic;
};

struct OrdersConfig {
  double min_window_min = 0, max_window_min = 0;
};

struct EpisodeConfig {
  int start_min = 0, end_min = 0;  // minutes after local midnight
};

struct SimConfig {
  double micro_step_min = 0;
  int K = 0;  // micro steps per macro step
};

struct UavConfig {
  int count = 0;
  double battery_kj = 0, reserve_fraction = 0, max_speed_kmh = 0, charge_kw = 0, ready_fraction = 0;
};

struct SensingConfig {
  int count = 0;
  double window_min_h = 0, window_max_h = 0, duration_min = 0;
};

enum class EnergyModelKind { kPaper, kRotaryWing };

// Zeng, Xu & Zhang (2019) rotary-wing constants (docs/model.md §5.2).
struct RotaryWingConfig {
  double weight_n = 0, air_density = 0, rotor_radius_m = 0, disc_area_m2 = 0, blade_omega_rad_s = 0,
         tip_speed_ms = 0, solidity = 0, fuselage_drag_ratio = 0, induced_correction = 0,
         profile_drag_coeff = 0;
};

struct EnergyConfig {
  EnergyModelKind model = EnergyModelKind::kPaper;
  double k1 = 0, k2 = 0;  // J*min^2/m^2, J*min^3/m^3
  RotaryWingConfig rotary;
};

struct ObjectiveConfig {
  double w_z = 0, w_o = 0, w_e = 0;
};

struct CoverageConfig {
  std::array<int, 2> grid{};  // rows (latitude), cols (longitude)
  double slot_min = 0;
  std::vector<std::array<int, 3>> levels;  // block sizes (rows, cols, slots) per level
  double alpha = 0;
};

struct RewardConfig {
  double timeout_penalty = 0, lambda_shape = 0;
};

struct SyntheticWeatherConfig {
  uint64_t seed = 0;
  double weibull_shape = 0, mean_speed_ms = 0, ar1 = 0, diurnal_amplitude = 0,
         direction_step_deg = 0;
};

struct WeatherConfig {
  std::string base_url;
  double timeout_s = 0;
  int retries = 0;
  double backoff_s = 0;
  int max_gap_h = 0;
  SyntheticWeatherConfig synthetic;
};

// PPO hyperparameters (docs/methods.md §12), one set per stage.
struct PpoConfig {
  double gamma = 0, gae_lambda = 0, clip = 0, lr = 0;
  int rollout = 0, minibatches = 0, epochs = 0;
  bool anneal_lr = false, clip_value = false, normalize_rewards = false;
  double ent_coef = 0, vf_coef = 0, max_grad_norm = 0;
  // Measure the policy gradient's signal-to-noise each update: the cosine between the gradients
  // of two random halves of the rollout (curve.csv's grad_cosine; one more pass of each).
  bool measure_snr = false;
  // The anchored warm start (docs/methods.md §14). Stop an update's epochs once an epoch's mean
  // approx-KL exceeds target_kl (0: never); fit only the critic's own weights for the first
  // critic_warmup_updates updates (the policy is as it started); then ramp the learning rate
  // linearly over lr_warmup_updates updates.
  double target_kl = 0;
  int critic_warmup_updates = 0, lr_warmup_updates = 0;
  // Centre each minibatch's advantages before scaling them (true, CleanRL's default); false keeps
  // their mean, for advantages that carry their own baseline (high.train.advantage = branch).
  bool center_advantages = true;
};

// The micro reward of the velocity controller, per UAV and micro step (docs/model.md §12.2),
// in cents. Two named profiles:
//
// profit (the default): J's own prices. + w_o per delivery, + w_z x the coverage gain of the
//   sensing it completes, - w_e per joule, and - minute_value per UAV-minute it uses: the
//   minutes it is away plus the minutes of charging its energy will need (energy / charge rate).
//   The minute's value is what J loses when a UAV is busy: measured, with minute_value = auto, as
//   w_o x deliveries / (flight + charging minutes) of the scripted dispatcher at v_max on train
//   days. A UAV stranded in flight loses the rest of its day: - minute_value x the minutes left.
//
// energy-saver: the operator's own prices, above J's for energy (the keys below):
//   + progress_per_km * ground km flown toward its waypoints
//   - energy_per_kj * kJ drawn
//   - (time_per_min + queue_time_per_min * pending orders / fleet) * minutes away from the depot
//   - late_per_min * minutes a carried order spends past its deadline
//   + delivery_bonus per delivery, sensing_bonus per sensing task, landing_bonus on landing
//   - forced_return_penalty when forced home, - stranded_penalty when the battery runs out
//   - deficit_per_kj * kJ the UAV is behind its plan (battery below reserve + planned route), a
//     dense warning that it is flying faster than the energy it was planned with allows.
// In the paper's energy model the energy per metre is almost proportional to the ground speed,
// so energy is saved only by flying slower, which costs UAV time. The time price therefore
// grows with the orders waiting at the depot: a UAV flies economically when nobody needs it
// and fast when orders queue; the deadline term makes it hurry a late order.
enum class LowRewardProfile { kProfit, kEnergySaver };

struct LowRewardConfig {
  LowRewardProfile profile = LowRewardProfile::kProfit;
  std::optional<double> minute_value;  // cents per UAV-minute; empty = auto (measured)
  double progress_per_km = 0, energy_per_kj = 0, time_per_min = 0, queue_time_per_min = 0,
         late_per_min = 0;
  double delivery_bonus = 0, sensing_bonus = 0, landing_bonus = 0;
  double forced_return_penalty = 0, stranded_penalty = 0, deficit_per_kj = 0;
};

// Where Stage I starts: `best-constant` sets the policy's mean to the constant airspeed fraction
// (of init_fractions) with the highest J on the validation episodes, so training starts from
// the simplest competitor and model selection keeps it unless training beats it; `center` is
// plain PPO from the middle of the action range.
enum class LowInit { kBestConstant, kCenter };

// When model selection replaces the kept policy with a candidate (docs/methods.md §12):
// `significant` when its paired 95 % interval against the kept one lies above 0, `mean` when
// its mean J is higher at all. Selecting on noise favours lucky candidates, which then do
// worse on the test days.
enum class SelectRule { kSignificant, kMean };

struct LowTrainConfig {
  int64_t total_steps = 0;  // UAV transitions
  int num_envs = 0;
  uint64_t seed = 0;
  std::string dispatcher;    // scripted dispatcher producing the legs
  int eval_every = 0;        // updates between validations
  int val_days = 0;          // 0 = every val day
  int val_seeds = 0;         // episode seeds 0..val_seeds-1 on each validation day
  int checkpoint_every = 0;  // updates between checkpoints
  double init_log_std = 0;
  LowInit init = LowInit::kBestConstant;
  SelectRule select = SelectRule::kSignificant;
  std::vector<double> init_fractions;
  bool plan_at_init = true;  // with best-constant: plan routes at that fraction, not
                             // low.plan_speed_fraction
};

// How the learned controller's routes are costed: `fixed` plans every route at
// plan_speed_fraction (the literal reading, docs/model.md §9.4); `range` plans routes a full
// battery covers at v_max at v_max, and only longer ones at plan_speed_fraction.
enum class PlanSpeedMode { kFixed, kRange };

struct LowConfig {
  double plan_speed_fraction = 0, min_speed_fraction = 0;
  PlanSpeedMode plan_speed_mode = PlanSpeedMode::kRange;
  double fixed_speed_fraction =
      0;  // the `fixed` speed controller's airspeed (and planning) fraction
  double plan_ground_floor_fraction = 0;  // legs are planned fast enough to keep this ground speed
  bool safety_cap =
      false;  // cap the learned airspeed at the planning airspeed when v_max is unaffordable
  int hidden = 0;
  LowRewardConfig reward;
  LowTrainConfig train;
  PpoConfig ppo;
};

// Where Stage II starts: `sfg` clones the sensing-first greedy dispatcher's decisions before
// PPO (behaviour cloning, so training starts from the rule it could imitate and model selection
// keeps it unless training beats it); `random` is plain PPO from random weights.
enum class HighInit { kSfg, kRandom };
// Whose decisions the clone learns (docs/methods.md §14): SFG's, or the Rollout planner's over it
// on fair futures (§17), then refined by DAgger rounds.
enum class Teacher { kSfg, kRollout };

// What the critic sees at the end of the day (docs/methods.md §14): `terminal`, the value 0,
// since nothing after the day counts in J and the day always ends at the same time; `bootstrap`
// treats it as a time limit and bootstraps from the critic at the last observation, a state no
// target ever anchors, which let the critic drift without bound (value loss ~1e14 in Hangzhou).
enum class DayEnd { kTerminal, kBootstrap };

// How Stage II's policy gradient credits a decision (docs/methods.md §14): GAE over the day's
// rewards, or branches of the episode at the decision (the sampled action and other draws of
// the policy, each played on by the greedy policy on the same day, seed and wind), the sampled
// branch's J against the others' mean.
enum class Advantage { kGae, kBranch };
// What a branched decision's value is compared with: the mean of the policy's other draws
// (leave-one-out), or the mean of holding and SFG's choice on the same observation (a baseline
// that never depends on the sampled action either, so both are unbiased).
enum class BranchBaseline { kDraws, kHoldAndSfg };

struct HighTrainConfig {
  int64_t total_steps = 0;  // macro decisions
  int num_envs = 0;
  uint64_t seed = 0;
  int eval_every = 0, val_days = 0, val_seeds = 0, checkpoint_every = 0;
  HighInit init = HighInit::kSfg;
  Teacher teacher = Teacher::kSfg;
  int dagger_rounds = 0;         // rounds of the clone's own states relabelled by the teacher
  int64_t dagger_decisions = 0;  // decisions per round
  SelectRule select = SelectRule::kSignificant;
  int64_t bc_decisions = 0;  // decisions of the cloned dispatcher to learn from
  int bc_epochs = 0;
  DayEnd day_end = DayEnd::kTerminal;
  Advantage advantage = Advantage::kGae;
  int branch_draws = 0;           // the policy's other draws a branched decision is compared with
  double branch_horizon_min = 0;  // how far each branch is played; 0 = to the day's end
  BranchBaseline branch_baseline = BranchBaseline::kDraws;
  // init = sfg: the weight of KL(policy || clone) in every PPO update (0: no anchor).
  double kl_to_clone = 0;
  // After training, the kept policy, the start and SFG play the val days with these many more
  // seeds (val_seeds, val_seeds + 1, ...), episodes selection never saw (0: no confirmation).
  int confirm_seeds = 0;
};

// Stage II: the TSRL dispatcher (docs/methods.md §5, §14).
struct HighConfig {
  int embed = 0, hidden = 0, head_hidden = 0, heads = 0;
  HighTrainConfig train;
  PpoConfig ppo;
};

// The Rollout planner (docs/methods.md §17).
enum class RolloutFuture { kSampled, kClairvoyant };
struct RolloutConfig {
  std::string base;    // a method name (its dispatcher plays on in the forks)
  int candidates = 0;  // best-ranked pairs tried besides the base's choice and holding; 0 = all
  int samples = 0;
  RolloutFuture future = RolloutFuture::kSampled;
  double horizon_min = 0;  // 0 = the day's end
  double forecast_tau_min = 0;
};

// The tables' statistics over training runs (docs/methods.md §16).
struct StatsConfig {
  int bootstrap_reps = 2000;
  uint64_t bootstrap_seed = 0;
  std::string reference;  // summary.csv's second reference (a method name; "none": no second)
};

struct Config {
  CityConfig city;
  DataConfig data;
  OrdersConfig orders;
  EpisodeConfig episode;
  SimConfig sim;
  UavConfig uav;
  SensingConfig sensing;
  EnergyConfig energy;
  ObjectiveConfig objective;
  CoverageConfig coverage;
  RewardConfig reward;
  WeatherConfig weather;
  LowConfig low;
  HighConfig high;
  RolloutConfig rollout;
  StatsConfig stats;
};

// Where the values of one load came from, for provenance.
struct ConfigSources {
  std::vector<std::string> config_files;
  std::vector<std::string> overrides;  // "key=value" as given
};

// Loads the default preset, then every file in `files`, then every "key=value" in `sets`.
// A file may also name an embedded preset ("shanghai"). Throws UsageError naming the file and
// line, or the --set, and the key with its allowed values, on any unknown key, wrong type or
// out-of-range value.
Config LoadConfig(const std::vector<std::string>& files, const std::vector<std::string>& sets);

// Like LoadConfig but starting from a resolved config.yaml (e.g. a city folder's) instead of the
// default preset.
Config LoadConfigOver(const std::string& base_file, const std::vector<std::string>& files,
                      const std::vector<std::string>& sets);

// `config` with every "key=value" of `sets` applied, checked as --set values are.
Config ApplySets(const Config& config, const std::vector<std::string>& sets);

// The fully resolved config as YAML, every key present, in schema order.
std::string ConfigToYaml(const Config& config);

// Every key of the schema, dotted, in schema order.
std::vector<std::string> ConfigKeys();
// The value of one key as YAML text (flow style), e.g. for tables and messages.
std::string ConfigValueText(const Config& config, const std::string& key);

// Checks `text` as a value of config key `key` would be checked in a file (type and range) and
// returns the integer; throws UsageError naming `origin` (e.g. "--uavs") and the allowed values.
int64_t ParseIntegerAs(const std::string& key, const std::string& text, const std::string& origin);
// The same for an integer option with no config key behind it: decimal digits alone ("0x10",
// "1e3" and " 5" are refused).
int64_t ParseIntegerIn(const std::string& text, int64_t lo, int64_t hi, const std::string& origin);

// km/h -> m/min.
inline double KmhToMpm(double kmh) { return kmh * 1000.0 / 60.0; }

}  // namespace tsrl
