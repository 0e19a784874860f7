// The config schema's key table: every key, its type, its allowed values, its doc and where it
// lives in Config, in the order `tsrl config` prints them. The field builders are in
// schema_fields.h; loading files and --set values is config_loader.cpp.

#include "core/config/schema.h"

#include <initializer_list>

#include "core/util/error.h"

namespace tsrl::schema {

namespace {

// The key's name and an accessor that works on a Config and on a const Config.
#define TSRL_KEY(path) \
#path, [](auto& c) -> auto& { return c.path; }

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
         [=](YAML::Emitter& e, const Config& c) { e << FormatDouble(get(c).*member); }});
  };
  auto integer = [&](const char* name, double lo, double hi, const char* doc, auto member) {
    std::string key = k(name);
    std::string exp = RangeText("integer", lo, hi, false);
    f.push_back({key, doc,
                 [=](Config& c, const YAML::Node& n) {
                   get(c).*member = static_cast<int>(ParseInteger(n, lo, hi, exp));
                 },
                 [=](YAML::Emitter& e, const Config& c) { e << std::to_string(get(c).*member); }});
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
  flag("measure_snr",
       "each update, the cosine between the policy gradients of two random halves of the "
       "rollout (curve.csv's grad_cosine; costs one more pass)",
       &PpoConfig::measure_snr);
  real("target_kl", 0, 100,
       "stop an update's epochs once an epoch's mean approx-KL exceeds this (0: never)",
       &PpoConfig::target_kl);
  integer("critic_warmup_updates", 0, 1e6,
          "first updates that fit only the critic's own weights (the policy stays as it started)",
          &PpoConfig::critic_warmup_updates);
  integer("lr_warmup_updates", 0, 1e6,
          "updates over which the learning rate ramps linearly to lr, after the critic's warm-up",
          &PpoConfig::lr_warmup_updates);
  flag("center_advantages",
       "centre each minibatch's advantages before scaling them (false: only scale, keeping a "
       "sign they share, for advantages with their own baseline)",
       &PpoConfig::center_advantages);
  return f;
}

std::vector<Field> Concat(std::initializer_list<std::vector<Field>> parts) {
  std::vector<Field> all;
  for (const auto& p : parts) all.insert(all.end(), p.begin(), p.end());
  return all;
}

}  // namespace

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
           Choice<Teacher>(TSRL_KEY(high.train.teacher),
                           {{"sfg", Teacher::kSfg}, {"rollout", Teacher::kRollout}},
                           "whose decisions the clone learns (init = sfg): SFG's, or the "
                           "Rollout planner's over SFG (rollout.*)"),
           Int(TSRL_KEY(high.train.dagger_rounds), 0, 100,
               "after cloning: rounds of the clone's own states relabelled by the teacher, "
               "added to the demonstrations and refitted (DAgger)"),
           Int(TSRL_KEY(high.train.dagger_decisions), 1, 1e9,
               "decisions the clone plays per DAgger round"),
           Int(TSRL_KEY(high.train.bc_epochs), 1, 1000, "passes over them"),
           Choice<Advantage>(TSRL_KEY(high.train.advantage),
                             {{"gae", Advantage::kGae}, {"branch", Advantage::kBranch}},
                             "the policy gradient's credit for a decision: GAE over the day's "
                             "rewards, or branches of the episode at it (the sampled action "
                             "against the policy's other draws, each played on by the greedy "
                             "policy on the same day and wind)"),
           Int(TSRL_KEY(high.train.branch_draws), 1, 64,
               "advantage = branch: the policy's other draws the sampled action is compared "
               "with"),
           Real(TSRL_KEY(high.train.branch_horizon_min), 0, 1440,
                "advantage = branch: how far each branch is played, minutes (0 = to the day's "
                "end)"),
           Choice<BranchBaseline>(
               TSRL_KEY(high.train.branch_baseline),
               {{"draws", BranchBaseline::kDraws}, {"hold-and-sfg", BranchBaseline::kHoldAndSfg}},
               "advantage = branch: the sampled branch's J against the mean of the policy's "
               "other draws (draws) or of holding and SFG's choice (hold-and-sfg)"),
           Int(TSRL_KEY(high.train.confirm_seeds), 0, 1000,
               "after training: the kept policy, the start and SFG on the val days with this "
               "many seeds past val_seeds, episodes selection never saw (0: none)"),
           Real(TSRL_KEY(high.train.kl_to_clone), 0, 1e6,
                "init = sfg: weight of KL(policy || clone) in every update, an anchor to the "
                "warm start (0: none)"),
           Choice<DayEnd>(TSRL_KEY(high.train.day_end),
                          {{"terminal", DayEnd::kTerminal}, {"bootstrap", DayEnd::kBootstrap}},
                          "the critic's target at the day's end: 0 (terminal) or the critic "
                          "at the last observation (bootstrap, a time limit)"),
       },
       PpoFieldList(
           "high.ppo", [](auto& c) -> auto& { return c.high.ppo; }),
       {
           // the Rollout planner (docs/methods.md §17)
           Text(TSRL_KEY(rollout.base), "the method whose dispatcher plays on in every fork"),
           Int(TSRL_KEY(rollout.candidates), 0, 100000,
               "first decisions tried besides the base's own choice and holding: the base's "
               "best-ranked pairs (0 = every valid pair)"),
           Int(TSRL_KEY(rollout.samples), 1, 10000,
               "sampled futures per candidate, the same for every candidate"),
           Choice<RolloutFuture>(
               TSRL_KEY(rollout.future),
               {{"sampled", RolloutFuture::kSampled}, {"clairvoyant", RolloutFuture::kClairvoyant}},
               "sampled: train days' orders and wind after now (fair); "
               "clairvoyant: the episode's own (a reference, never a baseline)"),
           Real(TSRL_KEY(rollout.horizon_min), 0, 1440,
                "how far each fork is played, minutes (0 = to the day's end)"),
           Positive(TSRL_KEY(rollout.forecast_tau_min), 1e6,
                    "time constant of the sampled wind's persistence, minutes"),
       },
       {
           // the tables' statistics over training runs (docs/methods.md §16)
           Int(TSRL_KEY(stats.bootstrap_reps), 1, 1e7,
               "repetitions of the two-level bootstrap over training runs and episodes"),
           Seed(TSRL_KEY(stats.bootstrap_seed), "seed of the bootstrap's draws"),
           Text(TSRL_KEY(stats.reference),
                "summary.csv's second reference: every row's Δ against this method flown by "
                "the same speed controller (none: no second reference)"),
       }});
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

}  // namespace tsrl::schema

namespace tsrl {

using schema::Schema;

std::string ConfigToYaml(const Config& config) {
  YAML::Emitter e;
  schema::ConfigureEmitter(&e);
  e << YAML::BeginMap;
  std::vector<std::string> open;  // the sections the emitter is inside
  for (const auto& field : Schema()) {
    std::vector<std::string> parts = Split(field.key, '.');
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common])
      ++common;
    for (; open.size() > common; open.pop_back()) e << YAML::EndMap;
    for (size_t i = common; i + 1 < parts.size(); ++i) {
      e << YAML::Key << parts[i] << YAML::Value << YAML::BeginMap;
      open.push_back(parts[i]);
    }
    e << YAML::Key << parts.back() << YAML::Value;
    field.emit(e, config);
  }
  for (; !open.empty(); open.pop_back()) e << YAML::EndMap;
  e << YAML::EndMap;
  if (!e.good()) throw RuntimeError("cannot write the config as YAML: " + e.GetLastError());
  return std::string(e.c_str()) + "\n";
}

std::vector<std::string> ConfigKeys() {
  std::vector<std::string> keys;
  for (const auto& f : Schema()) keys.push_back(f.key);
  return keys;
}

}  // namespace tsrl
