# tsrl preset: hangzhou in its contended world (docs/methods.md §17), written by
# experiments/scripts/contended_preset.py from the headroom map
#   out/paper-headroom/sweeps/headroom-hangzhou/sweep.csv
# The rule (it looks at no learned method): the cell whose Rollout (fair futures) has
# the highest lower end of its 95 % interval against SFG, both under the cell's
# learned controller. Every cell (Rollout's Δ vs SFG, its interval):
#   cell-0000 uav.count = 5, sensing.count = 20, weather.synthetic.mean_speed_ms = 3.5: +0.88 % [+0.22, +1.54]
#   cell-0001 uav.count = 5, sensing.count = 20, weather.synthetic.mean_speed_ms = 5.5: +0.71 % [-0.24, +1.66]
#   cell-0002 uav.count = 5, sensing.count = 60, weather.synthetic.mean_speed_ms = 3.5: +1.01 % [+0.52, +1.50]
#   cell-0003 uav.count = 5, sensing.count = 60, weather.synthetic.mean_speed_ms = 5.5: +0.18 % [-1.21, +1.57]
#   cell-0004 uav.count = 5, sensing.count = 150, weather.synthetic.mean_speed_ms = 3.5: +1.00 % [+0.36, +1.64]
#   cell-0005 uav.count = 5, sensing.count = 150, weather.synthetic.mean_speed_ms = 5.5: +1.21 % [+0.40, +2.03]
#   cell-0006 uav.count = 10, sensing.count = 20, weather.synthetic.mean_speed_ms = 3.5: +0.18 % [-0.16, +0.52]
#   cell-0007 uav.count = 10, sensing.count = 20, weather.synthetic.mean_speed_ms = 5.5: +0.24 % [-0.55, +1.02]
#   cell-0008 uav.count = 10, sensing.count = 60, weather.synthetic.mean_speed_ms = 3.5: +0.51 % [+0.12, +0.90]
#   cell-0009 uav.count = 10, sensing.count = 60, weather.synthetic.mean_speed_ms = 5.5: +0.48 % [-0.01, +0.96]
#   cell-0010 uav.count = 10, sensing.count = 150, weather.synthetic.mean_speed_ms = 3.5: +0.56 % [+0.25, +0.87]
#   cell-0011 uav.count = 10, sensing.count = 150, weather.synthetic.mean_speed_ms = 5.5: +0.55 % [-0.05, +1.15]
#   cell-0012 uav.count = 20, sensing.count = 20, weather.synthetic.mean_speed_ms = 3.5: +0.26 % [+0.00, +0.51]
#   cell-0013 uav.count = 20, sensing.count = 20, weather.synthetic.mean_speed_ms = 5.5: +0.08 % [-0.39, +0.54]
#   cell-0014 uav.count = 20, sensing.count = 60, weather.synthetic.mean_speed_ms = 3.5: +0.30 % [+0.03, +0.57]
#   cell-0015 uav.count = 20, sensing.count = 60, weather.synthetic.mean_speed_ms = 5.5: +0.37 % [-0.11, +0.86]
#   cell-0016 uav.count = 20, sensing.count = 150, weather.synthetic.mean_speed_ms = 3.5: +0.53 % [+0.36, +0.71]
#   cell-0017 uav.count = 20, sensing.count = 150, weather.synthetic.mean_speed_ms = 5.5: +0.54 % [+0.19, +0.89]
#   cell-0018 uav.count = 30, sensing.count = 20, weather.synthetic.mean_speed_ms = 3.5: +0.22 % [+0.04, +0.40]
#   cell-0019 uav.count = 30, sensing.count = 20, weather.synthetic.mean_speed_ms = 5.5: -0.15 % [-0.53, +0.22]
#   cell-0020 uav.count = 30, sensing.count = 60, weather.synthetic.mean_speed_ms = 3.5: +0.50 % [+0.35, +0.65]
#   cell-0021 uav.count = 30, sensing.count = 60, weather.synthetic.mean_speed_ms = 5.5: +0.19 % [-0.25, +0.62]
#   cell-0022 uav.count = 30, sensing.count = 150, weather.synthetic.mean_speed_ms = 3.5: +0.64 % [+0.53, +0.74]  <- chosen
#   cell-0023 uav.count = 30, sensing.count = 150, weather.synthetic.mean_speed_ms = 5.5: +0.89 % [+0.51, +1.26]
# Everything else is hangzhou.yaml's.
city:
  name: "hangzhou"
  bbox: [30.11, 30.44, 120.04, 120.37]   # lat_min, lat_max, lng_min, lng_max (paper Table 1)
  start_date: 2022-05-01
  end_date: 2022-07-31
  timezone: "Asia/Shanghai"              # UTC+8, no DST
  depot: null                            # [lng, lat]; null = median of accept GPS

data:
  orders_per_day: 248        # real: per-day cap (0 keeps all); synthetic: Poisson mean (22772/92)
  avg_od_km: 7.72            # synthetic generator target (paper Table 1)
  split: [72, 10, 10]        # train/val/test days, chronological
  seed: 0
  synthetic:
    clusters: 12             # destination clusters around the depot
    cluster_spread: 0.25     # cluster radius / avg_od_km
    delay_median_min: 100    # courier delivery delay, log-normal median
    delay_sigma: 0.55
    depot_jitter: 0.15       # depot offset from the bbox centre (fraction of half-span)

orders:
  min_window_min: 60         # deadline window = clamp(delivery - accept, min, max)
  max_window_min: 480

episode:
  start: "06:00"
  end: "22:00"

sim:
  micro_step_min: 5
  K: 5                       # micro steps per dispatcher decision

uav:
  count: 30
  battery_kj: 1000
  reserve_fraction: 0.2
  max_speed_kmh: 30          # paper 4.2
  charge_kw: 0.277778        # 16.7 kJ/min: a full charge in an hour
  ready_fraction: 0.8        # a force-returned UAV charges to this before flying again

sensing:
  count: 150
  window_min_h: 10
  window_max_h: 15
  duration_min: 1

energy:
  model: paper               # paper | rotary-wing
  k1: 0.04                   # J*min^2/m^2 (the paper prints 1e-5; see paper-literal.yaml)
  k2: 4.0e-6                 # J*min^3/m^3 (the paper prints 1e-9)
  rotary:                    # Zeng, Xu & Zhang 2019 (docs/model.md §5.2)
    weight_n: 20
    air_density: 1.225
    rotor_radius_m: 0.4
    disc_area_m2: 0.503
    blade_omega_rad_s: 300
    tip_speed_ms: 120
    solidity: 0.05
    fuselage_drag_ratio: 0.6
    induced_correction: 0.1
    profile_drag_coeff: 0.012

objective:
  w_z: 2000                  # cents per unit of coverage phi
  w_o: 200                   # cents per completed order
  w_e: 1.0e-5                # cents per joule

coverage:
  grid: [20, 20]             # rows (lat) x cols (lng), uniform in degrees over the bbox
  slot_min: 60
  levels: [[1, 1, 1], [2, 2, 2], [4, 4, 4]]   # block sizes (rows, cols, slots)
  alpha: 0.5

reward:                      # training signals only; evaluation reports J
  timeout_penalty: 200
  lambda_shape: 2.0e-4

weather:
  base_url: "https://archive-api.open-meteo.com"
  timeout_s: 15               # give up an attempt that connects or sends nothing for this long
  retries: 3
  backoff_s: 2.0              # first retry delay, doubled each retry (worst case ~75 s in all)
  max_gap_h: 3               # gaps up to this many hours are linearly filled
  synthetic:
    seed: 0
    weibull_shape: 2
    mean_speed_ms: 3.5       # at 100 m
    ar1: 0.9
    diurnal_amplitude: 0.2
    direction_step_deg: 8

low:
  plan_speed_fraction: 0.7   # the learned controller plans feasibility at 0.7 v_max ...
  plan_speed_mode: range     # ... for routes beyond v_max's full-battery range (fixed: for all)
  min_speed_fraction: 0.3    # and flies in [0.3, 1] v_max
  plan_ground_floor_fraction: 0.35  # into headwinds, legs are planned fast enough to keep 0.35 v_max
  safety_cap: true           # no faster than planned while the battery cannot pay for v_max
  fixed_speed_fraction: 0.7  # the `fixed` speed controller: constant airspeed, planned at the same
  hidden: 256
  reward:                    # per UAV and micro step, in cents (docs/model.md §12.2)
    profile: profit          # J's own prices; energy-saver: the operator's prices below
    minute_value: auto       # cents per UAV-minute (away, or charging); auto = measured on train days
    # The energy-saver profile's prices (unused by profit):
    progress_per_km: 0.0
    energy_per_kj: 0.3         # 30x the profit's 1e-5 cents/J: the operator's price of energy
    time_per_min: 2.0          # a UAV-minute is worth ~2 cents of deliveries on average
    queue_time_per_min: 2.0    # more per pending order per UAV: time is dear when orders wait
    late_per_min: 2.0          # per minute a carried order is past its deadline
    delivery_bonus: 200        # w_o
    sensing_bonus: 50
    landing_bonus: 0
    forced_return_penalty: 200 # a delivery lost
    stranded_penalty: 1000
    deficit_per_kj: 0.0        # per step, per kJ behind the planned energy
  train:
    total_steps: 1500000     # UAV transitions (--steps)
    num_envs: 4
    seed: 0                  # (--seed)
    dispatcher: sfg          # scripted dispatcher producing delivery, sensing and return legs
    eval_every: 50           # updates between validations (model selection on val days)
    val_days: 0              # 0 = every val day
    val_seeds: 3             # the same (day, seed) episodes for every candidate, paired
    checkpoint_every: 50
    init_log_std: -1.0
    init: best-constant      # start at the best constant airspeed (center: plain PPO)
    select: significant      # keep a candidate only when it beats the kept one significantly
    init_fractions: [0.6, 0.7, 0.8, 0.9, 1.0]
    plan_at_init: true       # plan at that fraction, so the start flies exactly as the constant
  ppo:
    gamma: 0.99
    gae_lambda: 0.95
    clip: 0.2
    lr: 3.0e-4
    anneal_lr: true
    rollout: 256             # transitions per update, in 4 minibatches of 64 (docs/methods.md §12)
    minibatches: 4
    epochs: 2                # see README: per-sample cost of a 256-wide MLP on one core
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
    clip_value: false
    normalize_rewards: true
    measure_snr: false       # grad_cosine: the policy gradients of two halves of a rollout
    target_kl: 0             # stop an update's epochs past this approx-KL (0: never)
    critic_warmup_updates: 0 # first updates fit only the critic (the policy as it started)
    lr_warmup_updates: 0     # then the learning rate ramps up over this many updates
    center_advantages: true  # centre each minibatch's advantages (false: scale only)
high:                        # Stage II: the TSRL sensing dispatcher
  embed: 128
  hidden: 256
  head_hidden: 128
  heads: 4
  train:
    total_steps: 120000      # dispatcher decisions (--steps)
    num_envs: 4
    seed: 0                  # (--seed)
    eval_every: 25           # updates between validations (model selection on val days)
    val_days: 0              # 0 = every val day
    val_seeds: 3
    checkpoint_every: 25
    init: sfg                # clone SFG before PPO (random: plain PPO)
    select: significant
    bc_decisions: 20000
    bc_epochs: 12            # ~94 % of SFG's decisions reproduced (4 epochs: 85 %)
    teacher: sfg             # whose decisions are cloned: sfg | rollout (the planner, rollout.*)
    dagger_rounds: 0         # then rounds of the clone's own states relabelled by the teacher
    dagger_decisions: 5000   # decisions per round
    day_end: terminal        # the critic's target at the day's end (bootstrap: a time limit)
    advantage: gae           # the policy's credit: gae | branch (the sampled action's branch of
                             # the episode against the policy's other draws, same day and wind)
    branch_draws: 2          # branch: the other draws
    branch_horizon_min: 0    # branch: how far each branch is played (0 = to the day's end)
    branch_baseline: draws   # branch: compared with the other draws | hold-and-sfg
    kl_to_clone: 0           # weight of KL(policy || clone) in every update (0: none)
    confirm_seeds: 0         # then kept vs start vs SFG on this many unseen val seeds
  ppo:
    gamma: 0.99              # per macro step
    gae_lambda: 0.95
    clip: 0.2
    lr: 3.0e-4
    anneal_lr: true
    rollout: 256
    minibatches: 4
    epochs: 4
    ent_coef: 0.003
    vf_coef: 0.5
    max_grad_norm: 0.5
    clip_value: false
    normalize_rewards: true
    measure_snr: false       # grad_cosine: the policy gradients of two halves of a rollout
    target_kl: 0             # stop an update's epochs past this approx-KL (0: never)
    critic_warmup_updates: 0 # first updates fit only the critic (the policy as it started)
    lr_warmup_updates: 0     # then the learning rate ramps up over this many updates
    center_advantages: true  # centre each minibatch's advantages (false: scale only)
rollout:                     # the Rollout planner (docs/methods.md §17), beyond the paper
  base: "SFG"                # the method whose dispatcher plays on in every fork
  candidates: 6              # first decisions tried: the base's best-ranked pairs, its own choice
                             # and holding (0 = every valid pair)
  samples: 8                 # futures per candidate (sampled; the same for every candidate)
  future: sampled            # sampled: train days' orders and wind after now (fair);
                             # clairvoyant: the episode's own (a reference, never a baseline)
  horizon_min: 0             # how far each fork is played (0 = to the day's end)
  forecast_tau_min: 120      # the sampled wind: what blows now fading into the day's, min
stats:                       # the tables' intervals over training runs (docs/methods.md §16)
  bootstrap_reps: 2000       # two-level bootstrap repetitions (runs, then the shared episodes)
  bootstrap_seed: 0
  reference: "SFG"           # every row's Δ against SFG too (summary.csv's delta_vs_reference)
