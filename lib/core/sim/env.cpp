#include "core/sim/env.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace tsrl {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTimeEps = 1e-9;

inline float Clip(double v, double lo, double hi) {
  return static_cast<float>(std::clamp(v, lo, hi));
}

}  // namespace

const char* EventTypeName(EventType type) {
  switch (type) {
    case EventType::kOrderAssigned:
      return "order_assigned";
    case EventType::kOrderDelivered:
      return "order_delivered";
    case EventType::kOrderLate:
      return "order_late";
    case EventType::kOrderReturned:
      return "order_returned";
    case EventType::kSensingAssigned:
      return "sensing_assigned";
    case EventType::kSensingDone:
      return "sensing_done";
    case EventType::kSensingExpired:
      return "sensing_expired";
    case EventType::kSensingDropped:
      return "sensing_dropped";
    case EventType::kForcedReturn:
      return "forced_return";
    case EventType::kChargeStart:
      return "charge_start";
    case EventType::kChargeEnd:
      return "charge_end";
  }
  return "?";
}

SensingEnv::SensingEnv(const Config& config)
    : config_(config),
      energy_(config.energy),
      coverage_(config.coverage, config.city.bbox,
                config.episode.end_min - config.episode.start_min) {
  dt_ = config.sim.micro_step_min;
  start_ = config.episode.start_min;
  end_ = config.episode.end_min;
  num_steps_ = static_cast<int>(std::lround((end_ - start_) / dt_));
  v_max_ = KmhToMpm(config.uav.max_speed_kmh);
  capacity_j_ = config.uav.battery_kj * 1000;
  reserve_j_ = config.uav.reserve_fraction * capacity_j_;
  ready_j_ = config.uav.ready_fraction * capacity_j_;
  charge_rate_ = config.uav.charge_kw * 1000 * 60;  // kW -> J/min
  hover_min_ = config.sensing.duration_min;
  plan_ground_floor_ = config.low.plan_ground_floor_fraction * v_max_;
  set_planning_airspeed(v_max_);
  // Region half-size: half the larger side of the bbox, for scaling positions.
  Projection p(config.city.bbox.Centre());
  double x0, y0, x1, y1;
  p.ToXY({config.city.bbox.lng_min, config.city.bbox.lat_min}, &x0, &y0);
  p.ToXY({config.city.bbox.lng_max, config.city.bbox.lat_max}, &x1, &y1);
  half_size_m_ = std::max(x1 - x0, y1 - y0) / 2;

  const int n = config.uav.count, max_route = config.sensing.count + 2;
  uavs_.resize(n);
  for (auto& u : uavs_) u.route.reserve(max_route);
  plans_.resize(n);
  for (auto& plan : plans_) {
    plan.points.resize(max_route + 1);
    plan.leg_length.resize(max_route + 1);
    for (int f = 0; f < 2; ++f) {
      plan.leg_energy[f].resize(max_route + 1);
      plan.depart_time[f].resize(max_route + 1);
    }
  }
  tasks_.resize(config.sensing.count);
  depot_insertions_.resize(config.sensing.count);
  insert_position_.assign(size_t(n) * config.sensing.count, -1);
}

void SensingEnv::set_planning_airspeed(double airspeed_mpm) {
  plan_airspeed_ = std::clamp(airspeed_mpm, 1e-6, v_max_);
  plan_air_power_ = energy_.AirPower(plan_airspeed_);
  vmax_air_power_ = energy_.AirPower(v_max_);
  two_speed_plan_ = config_.low.plan_speed_mode == PlanSpeedMode::kRange && plan_airspeed_ < v_max_;
}

void SensingEnv::Reset(const DayScenario& day) {
  day_ = &day;
  if (static_cast<int>(day.tasks.size()) != num_tasks())
    throw std::invalid_argument(
        "scenario has " + std::to_string(day.tasks.size()) +
        " sensing tasks, the config says sensing.count = " + std::to_string(num_tasks()));
  step_ = 0;
  now_ = start_;
  ++state_version_;
  for (auto& u : uavs_) {
    u.pos = {0, 0};
    u.battery_j = capacity_j_;
    u.status = UavStatus::kIdle;
    u.carried = -1;
    u.route.clear();
    u.hover_left = 0;
    u.charging = false;
    u.stranded = false;
    u.step = {};
  }
  const int n_orders = static_cast<int>(day.orders.size());
  orders_.assign(n_orders, {});
  trip_energy_.assign(n_orders, 0);
  trip_energy_step_.assign(n_orders, -1);
  for (auto& t : tasks_) t = {};
  pending_.clear();
  pending_.reserve(n_orders);
  by_deadline_.resize(n_orders);
  for (int o = 0; o < n_orders; ++o) by_deadline_[o] = o;
  std::stable_sort(by_deadline_.begin(), by_deadline_.end(), [&](int a, int b) {
    return day.orders[a].deadline_min < day.orders[b].deadline_min;
  });
  next_release_ = next_deadline_ = 0;
  coverage_.Clear();
  metrics_ = {};
  metrics_.orders_total = n_orders;
  metrics_.sensing_total = num_tasks();
  metrics_.upper_bound = config_.objective.w_o * n_orders +
                         config_.objective.w_z * coverage_.PhiMax(config_.sensing.count);
  // Orders released before the episode start are queued at the start; those already past
  // their deadline time out at the start.
  ReleaseOrders(now_);
  FlagTimeouts(now_);
  AssignOrders(now_);
  UpdateProfit();
}

Vec2 SensingEnv::wind_mpm() const {
  if (!day_ || day_->wind_mpm.empty()) return {};
  return day_->wind_mpm[std::min<size_t>(step_, day_->wind_mpm.size() - 1)];
}

void SensingEnv::Emit(EventType type, double t, int uav, int order, int task, Vec2 pos) {
  if (sink_) sink_->OnEvent({t, uav, type, order, task, pos});
}

bool SensingEnv::TaskActive(int j) const {
  const SensingTask& t = day_->tasks[j];
  return tasks_[j].state == TaskState::kOpen && t.window_start <= now_ && now_ < t.window_end;
}

LegCost SensingEnv::PlanLeg(Vec2 d, double len) const {
  if (len <= 0) return {};
  const Vec2 wind = wind_mpm();
  double along, cross;
  WindComponents(wind, d.x / len, d.y / len, &along, &cross);
  double a = plan_airspeed_, air = plan_air_power_;
  double g = GroundSpeed(a, along, cross);
  if (g < plan_ground_floor_ && a < v_max_) {
    const double need = plan_ground_floor_ - along;
    a = std::min(v_max_, std::sqrt(need * need + cross * cross));
    air = energy_.AirPower(a);
    g = GroundSpeed(a, along, cross);
  }
  if (g <= 1e-9) return {kInf, kInf};
  const double t = len / g;
  return {t, (energy_.ground_coef() * g * g + air) * t};
}

LegCost SensingEnv::PlanLeg(Vec2 from, Vec2 to) const {
  Vec2 d = to - from;
  return PlanLeg(d, d.Norm());
}

LegCost SensingEnv::FastLeg(Vec2 d, double len) const {
  return EstimateLegVector(energy_.ground_coef(), d, len, wind_mpm(), v_max_, vmax_air_power_);
}

// The least energy home: at the planning airspeed (a UAV short of energy flies home slowly, and
// the safety cap keeps the learned controller to that).
double SensingEnv::DirectReturnEnergy(Vec2 from) const { return PlanLeg(from, {0, 0}).energy_j; }

double SensingEnv::MarginAtMaxJ(int i) const {
  const Uav& u = uavs_[i];
  if (u.route.empty()) return 0;
  const Vec2 wind = wind_mpm();
  const double air = energy_.AirPower(v_max_);
  double energy = EstimateLeg(energy_, u.pos, u.route.front().pos, wind, v_max_, air).energy_j;
  for (size_t k = 1; k < u.route.size(); ++k)
    energy += EstimateLeg(energy_, u.route[k - 1].pos, u.route[k].pos, wind, v_max_, air).energy_j;
  return std::max(u.battery_j - reserve_j_ - energy, -capacity_j_);
}

double SensingEnv::PlannedMarginJ(int i) const {
  const Uav& u = uavs_[i];
  if (u.route.empty()) return 0;
  double slow = 0, fast = 0;
  for (size_t k = 0; k < u.route.size(); ++k) {
    Vec2 from = k == 0 ? u.pos : u.route[k - 1].pos;
    Vec2 d = u.route[k].pos - from;
    double len = d.Norm();
    slow += PlanLeg(d, len).energy_j;
    if (two_speed_plan_) fast += FastLeg(d, len).energy_j;
  }
  double energy = two_speed_plan_ && PlansFast(fast) ? fast : slow;
  // A leg the wind blocks costs "everything": report a full battery short, not -infinity.
  return std::max(u.battery_j - reserve_j_ - energy, -capacity_j_);
}

double SensingEnv::TotalTargetDistance() const {
  double sum = 0;
  for (const auto& u : uavs_)
    if (!u.route.empty()) sum += Distance(u.pos, u.route.front().pos);
  return sum;
}

// ---------------------------------------------------------------------------------------------
// Planning: the one feasibility estimator (SPEC 3.5) and cheapest insertion (SPEC 3.6).

void SensingEnv::PlanRoute(int i, RoutePlan* plan) const {
  const Uav& u = uavs_[i];
  const Vec2 wind = wind_mpm();
  const double hover_power = energy_.HoverPower(wind.Norm());
  plan->points[0] = u.pos;
  int n = 1;
  if (u.route.empty()) {
    plan->points[n++] = {0, 0};  // an idle UAV's virtual route [depot]
  } else {
    for (const auto& w : u.route) plan->points[n++] = w.pos;
  }
  plan->num_points = n;
  const bool hovering = u.hover_left > 0;
  plan->first_insert = hovering ? 1 : 0;
  double t[2] = {now_, now_}, energy[2] = {0, 0}, length = 0;
  plan->depart_time[0][0] = plan->depart_time[1][0] = now_;
  const int plans = two_speed_plan_ ? 2 : 1;
  for (int k = 0; k + 1 < n; ++k) {
    Vec2 d = plan->points[k + 1] - plan->points[k];
    double len = d.Norm();
    plan->leg_length[k] = len;
    length += len;
    // Hover at a sensing waypoint before leaving it.
    double hover_minutes = 0;
    if (!u.route.empty() && u.route[k].kind == WaypointKind::kSensing)
      hover_minutes = (k == 0 && hovering) ? u.hover_left : hover_min_;
    for (int f = 0; f < plans; ++f) {
      LegCost leg = f == 0 ? PlanLeg(d, len) : FastLeg(d, len);
      plan->leg_energy[f][k] = leg.energy_j;
      energy[f] += leg.energy_j + hover_power * hover_minutes;
      t[f] += leg.time_min + hover_minutes;
      plan->depart_time[f][k + 1] = t[f];
    }
  }
  plan->total[0] = energy[0];
  plan->total[1] = plans == 2 ? energy[1] : energy[0];
  plan->chosen = plans == 2 && PlansFast(energy[1]) ? 1 : 0;
  plan->total_length = length;
  plan->hover_energy = hover_power * hover_min_;
}

bool SensingEnv::EvaluateInsertion(int i, const RoutePlan& plan, int j, int* position,
                                   double* added, double* direct) const {
  const SensingTask& task = day_->tasks[j];
  const Vec2 target = task.pos;
  // The position that adds the least distance (ties: the earliest).
  int best = -1;
  double best_added = kInf, best_in = 0, best_out = 0;
  double d_prev = Distance(plan.points[plan.first_insert], target);
  if (direct) *direct = plan.first_insert == 0 ? d_prev : Distance(plan.points[0], target);
  for (int p = plan.first_insert; p + 1 < plan.num_points; ++p) {
    double d_next = Distance(target, plan.points[p + 1]);
    double a = d_prev + d_next - plan.leg_length[p];
    if (a < best_added) {
      best_added = a;
      best = p;
      best_in = d_prev;
      best_out = d_next;
    }
    d_prev = d_next;
  }
  *position = best;
  *added = best_added;
  if (best < 0) return false;
  const Vec2 d_in = target - plan.points[best], d_out = plan.points[best + 1] - target;
  auto cost_with = [&](int f, double* arrival) {
    LegCost in = f == 0 ? PlanLeg(d_in, best_in) : FastLeg(d_in, best_in);
    LegCost out = f == 0 ? PlanLeg(d_out, best_out) : FastLeg(d_out, best_out);
    *arrival = plan.depart_time[f][best] + in.time_min;
    return plan.total[f] - plan.leg_energy[f][best] + in.energy_j + out.energy_j +
           plan.hover_energy;
  };
  double arrival;
  double energy = cost_with(0, &arrival);
  if (two_speed_plan_) {
    double fast_arrival, fast = cost_with(1, &fast_arrival);
    if (PlansFast(fast)) energy = fast, arrival = fast_arrival;
  }
  return energy + reserve_j_ <= uavs_[i].battery_j && arrival < task.window_end;
}

void SensingEnv::BuildDispatchObservation(DispatchObservation* obs) {
  const int n = num_uavs(), m = num_tasks();
  if (obs->num_uavs != n || obs->num_tasks != m || obs->uav.size() != size_t(n) * obs->kUavFeatures)
    obs->Resize(n, m);
  obs->time_min = now_;
  obs->any_valid = false;
  const double episode_len = end_ - start_;
  const double inv_half = 1.0 / half_size_m_;
  const Vec2 wind = wind_mpm();

  // Tasks.
  int active = 0;
  for (int j = 0; j < m; ++j) {
    const SensingTask& t = day_->tasks[j];
    bool is_active = TaskActive(j);
    active += is_active;
    obs->task_mask[j] = is_active;
    float* f = &obs->task[size_t(j) * obs->kTaskFeatures];
    f[0] = static_cast<float>(t.pos.x * inv_half);
    f[1] = static_cast<float>(t.pos.y * inv_half);
    f[2] = static_cast<float>((t.window_start - now_) / episode_len);
    f[3] = static_cast<float>((t.window_end - now_) / episode_len);
    f[4] = static_cast<float>(t.pos.Norm() * inv_half);
    f[5] = tasks_[j].state == TaskState::kDone
               ? 0.f
               : static_cast<float>(coverage_.Gain(coverage_.Cell(t.lnglat, now_ - start_)));
  }

  // Insertions for idle UAVs (all at the depot): a round trip to the task.
  bool depot_costed = false;
  auto cost_depot_insertions = [&] {
    const double hover = energy_.HoverPower(wind.Norm()) * hover_min_;
    for (int j = 0; j < m; ++j) {
      if (!obs->task_mask[j]) continue;
      const Vec2 t = day_->tasks[j].pos;
      const double d = t.Norm();
      LegCost out = PlanLeg(t, d), back = PlanLeg(t * -1.0, d);
      if (two_speed_plan_) {
        LegCost fast_out = FastLeg(t, d), fast_back = FastLeg(t * -1.0, d);
        if (PlansFast(fast_out.energy_j + fast_back.energy_j + hover))
          out = fast_out, back = fast_back;
      }
      depot_insertions_[j] = {d, out.energy_j + back.energy_j + hover, now_ + out.time_min};
    }
    depot_costed = true;
  };

  // UAVs and pairs.
  double battery_sum = 0;
  int busy = 0;
  for (int i = 0; i < n; ++i) {
    const Uav& u = uavs_[i];
    RoutePlan& plan = plans_[i];
    PlanRoute(i, &plan);
    battery_sum += u.battery_j / capacity_j_;
    busy += !IsLanded(u.status);
    uint8_t* pair = &obs->pair_mask[size_t(i) * (m + 1)];
    float* added_row = &obs->added_distance_m[size_t(i) * m];
    float* dist_row = &obs->distance_m[size_t(i) * m];
    int* pos_row = &insert_position_[size_t(i) * m];
    bool uav_valid = false;
    const bool eligible = CanTakeSensing(u.status);
    if (eligible && u.route.empty()) {  // idle at the depot
      if (!depot_costed) cost_depot_insertions();
      for (int j = 0; j < m; ++j) {
        const DepotInsertion& ins = depot_insertions_[j];
        bool ok = obs->task_mask[j] && ins.energy + reserve_j_ <= u.battery_j &&
                  ins.arrival < day_->tasks[j].window_end;
        pair[j + 1] = ok;
        pos_row[j] = ok ? 0 : -1;
        added_row[j] = ok ? static_cast<float>(2 * ins.distance) : 0.f;
        dist_row[j] =
            static_cast<float>(obs->task_mask[j] ? ins.distance : day_->tasks[j].pos.Norm());
        uav_valid |= ok;
      }
    } else {
      for (int j = 0; j < m; ++j) {
        pair[j + 1] = 0;
        pos_row[j] = -1;
        added_row[j] = 0.f;
        if (!eligible || !obs->task_mask[j]) {
          dist_row[j] = static_cast<float>(Distance(u.pos, day_->tasks[j].pos));
          continue;
        }
        int p;
        double added, direct;
        bool feasible = EvaluateInsertion(i, plan, j, &p, &added, &direct);
        dist_row[j] = static_cast<float>(direct);
        if (feasible) {
          pair[j + 1] = 1;
          pos_row[j] = p;
          added_row[j] = static_cast<float>(added);
          uav_valid = true;
        }
      }
    }
    pair[0] = uav_valid;
    obs->uav_mask[i] = uav_valid;
    obs->any_valid |= uav_valid;
    obs->carrying[i] = u.carried >= 0;

    float* f = &obs->uav[size_t(i) * obs->kUavFeatures];
    f[0] = static_cast<float>(u.pos.x * inv_half);
    f[1] = static_cast<float>(u.pos.y * inv_half);
    f[2] = static_cast<float>(u.battery_j / capacity_j_);
    for (int s = 0; s < kNumUavStatuses; ++s) f[3 + s] = static_cast<int>(u.status) == s;
    f[9] = u.carried >= 0;
    double target_dist = 0, cos_dir = 0, sin_dir = 0;
    if (!u.route.empty()) {
      Vec2 d = u.route.front().pos - u.pos;
      target_dist = d.Norm();
      if (target_dist > 0) cos_dir = d.x / target_dist, sin_dir = d.y / target_dist;
    }
    f[10] = static_cast<float>(target_dist * inv_half);
    f[11] = static_cast<float>(cos_dir);
    f[12] = static_cast<float>(sin_dir);
    f[13] =
        u.carried >= 0 ? Clip((day_->orders[u.carried].deadline_min - now_) / 480.0, -1, 1) : 0.f;
    f[14] = static_cast<float>((u.route.empty() ? 0.0 : plan.total_length) * inv_half);
    int queued = 0;
    for (const auto& w : u.route) queued += w.kind == WaypointKind::kSensing;
    f[15] = static_cast<float>(queued / 5.0);
    double route_energy = u.route.empty() ? 0.0 : plan.total[plan.chosen];
    f[16] = Clip((u.battery_j - reserve_j_ - route_energy) / capacity_j_, -1, 1);
  }
  plan_version_ = state_version_;

  float* g = obs->global.data();
  g[0] = static_cast<float>((now_ - start_) / episode_len);
  g[1] = static_cast<float>(wind.x / v_max_);
  g[2] = static_cast<float>(wind.y / v_max_);
  g[3] = static_cast<float>(double(pending_.size()) / n);
  g[4] = static_cast<float>(m ? double(active) / m : 0.0);
  g[5] = static_cast<float>(battery_sum / n);
  g[6] = static_cast<float>(double(busy) / n);
  double phi_max = coverage_.PhiMax(config_.sensing.count);
  g[7] = static_cast<float>(phi_max > 0 ? coverage_.Phi() / phi_max : 0.0);
}

bool SensingEnv::IsValidPair(int i, int j) {
  if (i < 0 || i >= num_uavs() || j < 0 || j >= num_tasks()) return false;
  if (!CanTakeSensing(uavs_[i].status) || !TaskActive(j)) return false;
  RoutePlan& plan = plans_[i];
  PlanRoute(i, &plan);
  int p;
  double added;
  return EvaluateInsertion(i, plan, j, &p, &added);
}

void SensingEnv::ApplyDispatch(MacroAction a) {
  if (a.task == MacroAction::kNoTask) return;
  const int i = a.uav, j = a.task;
  if (i < 0 || i >= num_uavs() || j < 0 || j >= num_tasks())
    throw std::invalid_argument("macro action out of range");
  int position = -1;
  if (plan_version_ == state_version_) {
    position = insert_position_[size_t(i) * num_tasks() + j];
  } else if (CanTakeSensing(uavs_[i].status) && TaskActive(j)) {
    PlanRoute(i, &plans_[i]);
    double added;
    if (!EvaluateInsertion(i, plans_[i], j, &position, &added)) position = -1;
  }
  if (position < 0)
    throw std::invalid_argument("invalid macro action (uav " + std::to_string(i) + ", task " +
                                std::to_string(j) + "): the mask does not allow it");
  Uav& u = uavs_[i];
  const SensingTask& task = day_->tasks[j];
  Waypoint w{task.pos, WaypointKind::kSensing, j};
  if (u.route.empty()) {  // idle at the depot
    u.route.push_back(w);
    u.route.push_back({{0, 0}, WaypointKind::kDepot, -1});
    TakeOff(i, now_);
  } else {
    u.route.insert(u.route.begin() + position, w);
  }
  tasks_[j].state = TaskState::kAssigned;
  tasks_[j].uav = i;
  if (u.status != UavStatus::kLowBatteryReturn) RefreshFlightStatus(i);
  Emit(EventType::kSensingAssigned, now_, i, -1, j, task.pos);
  ++state_version_;
}

// ---------------------------------------------------------------------------------------------
// Micro step.

void SensingEnv::MicroStep(std::span<const double> airspeed_mpm) {
  if (done()) throw std::logic_error("MicroStep after the episode ended");
  if (static_cast<int>(airspeed_mpm.size()) != num_uavs())
    throw std::invalid_argument("MicroStep needs one airspeed per UAV");
  const double t0 = now_, t1 = now_ + dt_;
  DropClosedSensingWaypoints(t0);
  for (int i = 0; i < num_uavs(); ++i) {
    Uav& u = uavs_[i];
    u.step = {};
    if (!u.route.empty() && !u.stranded) CheckForcedReturn(i, t0);
  }
  for (int i = 0; i < num_uavs(); ++i) {
    Uav& u = uavs_[i];
    if (u.route.empty()) {
      Charge(i, t0, dt_);
      continue;
    }
    if (u.stranded) continue;
    double a = airspeed_mpm[i];
    if (!(a >= 0)) a = 0;  // also NaN
    Fly(i, std::min(a, v_max_), t0);
  }
  ExpireClosedTasks(t1);
  FlagTimeouts(t1);
  ++step_;
  now_ = t1;
  ++state_version_;
  if (done()) {
    FinishEpisode();
  } else {
    ReleaseOrders(now_);
    AssignOrders(now_);
  }
  UpdateProfit();
  if (sink_) sink_->OnMicroStepEnd(*this);
}

double SensingEnv::Draw(int i, double power, double minutes, double t) {
  Uav& u = uavs_[i];
  double paid = minutes;
  double joules = power * minutes;
  if (joules > u.battery_j) {
    paid = power > 0 ? u.battery_j / power : minutes;
    joules = u.battery_j;
  }
  u.step.energy_j += joules;
  metrics_.energy_j += joules;
  u.battery_j -= joules;
  if (paid < minutes) {
    u.battery_j = 0;
    Strand(i, t + paid);
  }
  return paid;
}

void SensingEnv::Strand(int i, double t) {
  Uav& u = uavs_[i];
  if (u.status != UavStatus::kLowBatteryReturn) {
    // It was not yet heading home: it is now, for good (the same bookkeeping as a forced return).
    u.battery_j = 0;
    CheckForcedReturn(i, t);
  }
  u.status = UavStatus::kLowBatteryReturn;
  u.stranded = true;
  u.hover_left = 0;
  ++metrics_.uavs_stranded;
}

void SensingEnv::Fly(int i, double a, double t0) {
  Uav& u = uavs_[i];
  u.step.airspeed_mpm = a;
  const Vec2 wind = wind_mpm();
  const double air_power = energy_.AirPower(a);
  const double hover_power = energy_.HoverPower(wind.Norm());
  double t = t0, left = dt_;
  while (left > kTimeEps && !u.route.empty() && !u.stranded) {
    const Waypoint w = u.route.front();
    if (u.hover_left > 0) {
      double want = std::min(u.hover_left, left);
      double h = Draw(i, hover_power, want, t);
      u.hover_left -= h;
      u.step.flight_min += h;
      t += h;
      left -= h;
      if (h < want) break;  // stranded
      if (u.hover_left <= kTimeEps) {
        u.hover_left = 0;
        CompleteSensing(i, w.id, t);
      }
      continue;
    }
    Vec2 d = w.pos - u.pos;
    double len = d.Norm();
    if (len <= 1e-9) {
      u.pos = w.pos;
      Arrive(i, t);
      continue;
    }
    double along, cross;
    WindComponents(wind, d.x / len, d.y / len, &along, &cross);
    double g = GroundSpeed(a, along, cross);
    u.step.groundspeed_mpm = g;
    double power = energy_.ground_coef() * g * g + air_power;
    if (g <= 1e-9) {  // the wind wins: no progress, only the airspeed term is paid
      double h = Draw(i, power, left, t);
      u.step.flight_min += h;
      t += h;
      left = 0;
      break;
    }
    double to_arrive = len / g;
    double want = std::min(to_arrive, left);
    double h = Draw(i, power, want, t);
    u.step.flight_min += h;
    u.step.distance_m += g * h;
    t += h;
    left -= h;
    if (h < want) {  // stranded on the way
      u.pos = u.pos + d * (g * h / len);
      break;
    }
    if (to_arrive <= want) {
      u.pos = w.pos;
      Arrive(i, t);
    } else {
      u.pos = u.pos + d * (g * h / len);
    }
  }
  if (u.route.empty() && left > kTimeEps) Charge(i, t, left);
}

void SensingEnv::Arrive(int i, double t) {
  Uav& u = uavs_[i];
  const Waypoint w = u.route.front();
  switch (w.kind) {
    case WaypointKind::kDelivery: {
      OrderInfo& o = orders_[w.id];
      o.state = OrderState::kDelivered;
      o.delivered_at = t;
      ++metrics_.orders_done;
      ++u.step.delivered;
      if (t > day_->orders[w.id].deadline_min + kTimeEps) {
        ++metrics_.orders_late;
        ++u.step.delivered_late;
      }
      Emit(EventType::kOrderDelivered, t, i, w.id, -1, w.pos);
      u.carried = -1;
      u.route.erase(u.route.begin());
      RefreshFlightStatus(i);
      CheckForcedReturn(i, t);
      break;
    }
    case WaypointKind::kSensing: {
      if (t >= day_->tasks[w.id].window_end) {  // reached after the window closed
        tasks_[w.id].state = TaskState::kExpired;
        ++u.step.expired;
        Emit(EventType::kSensingExpired, t, i, -1, w.id, w.pos);
        u.route.erase(u.route.begin());
        RefreshFlightStatus(i);
        CheckForcedReturn(i, t);
      } else if (hover_min_ > 0) {
        u.hover_left = hover_min_;
      } else {
        CompleteSensing(i, w.id, t);
      }
      break;
    }
    case WaypointKind::kDepot:
      u.route.erase(u.route.begin());
      Land(i, t);
      break;
  }
}

void SensingEnv::CompleteSensing(int i, int task, double t) {
  Uav& u = uavs_[i];
  tasks_[task].state = TaskState::kDone;
  ++metrics_.sensing_done;
  ++u.step.sensed;
  coverage_.Add(coverage_.Cell(day_->tasks[task].lnglat, t - start_));
  Emit(EventType::kSensingDone, t, i, -1, task, day_->tasks[task].pos);
  u.route.erase(u.route.begin());
  RefreshFlightStatus(i);
  CheckForcedReturn(i, t);
}

void SensingEnv::RefreshFlightStatus(int i) {
  Uav& u = uavs_[i];
  if (u.route.empty() || u.status == UavStatus::kLowBatteryReturn) return;
  if (u.carried >= 0) {
    u.status = UavStatus::kDelivering;
    return;
  }
  bool sensing = false;
  for (const auto& w : u.route) sensing |= w.kind == WaypointKind::kSensing;
  u.status = sensing ? UavStatus::kAssigned : UavStatus::kReturning;
}

bool SensingEnv::CheckForcedReturn(int i, double t) {
  Uav& u = uavs_[i];
  if (u.route.empty() || u.status == UavStatus::kLowBatteryReturn) return false;
  // 1 J of slack keeps rounding from forcing home a UAV that flew exactly as planned.
  if (u.battery_j + 1.0 >= reserve_j_ + DirectReturnEnergy(u.pos)) return false;
  // Drop the sensing waypoints (their tasks go back to the pool if still open) and fly home.
  for (const auto& w : u.route) {
    if (w.kind != WaypointKind::kSensing) continue;
    TaskInfo& task = tasks_[w.id];
    task.uav = -1;
    if (t < day_->tasks[w.id].window_end) {
      task.state = TaskState::kOpen;
      Emit(EventType::kSensingDropped, t, i, -1, w.id, w.pos);
    } else {
      task.state = TaskState::kExpired;
      Emit(EventType::kSensingExpired, t, i, -1, w.id, w.pos);
    }
  }
  u.hover_left = 0;
  u.route.clear();
  u.route.push_back({{0, 0}, WaypointKind::kDepot, -1});
  u.status = UavStatus::kLowBatteryReturn;
  u.step.forced_return = true;
  ++metrics_.forced_returns;
  Emit(EventType::kForcedReturn, t, i, u.carried, -1, u.pos);
  return true;
}

void SensingEnv::Land(int i, double t) {
  Uav& u = uavs_[i];
  u.pos = {0, 0};
  if (u.carried >= 0) {  // brought back by a forced return: first in the queue again
    orders_[u.carried].state = OrderState::kPending;
    pending_.insert(pending_.begin(), u.carried);
    Emit(EventType::kOrderReturned, t, i, u.carried, -1, u.pos);
    u.carried = -1;
  }
  u.status = (u.status == UavStatus::kLowBatteryReturn && u.battery_j < ready_j_)
                 ? UavStatus::kCharging
                 : UavStatus::kIdle;
  if (u.battery_j < capacity_j_) {
    u.charging = true;
    Emit(EventType::kChargeStart, t, i, -1, -1, u.pos);
  }
}

void SensingEnv::Charge(int i, double t, double minutes) {
  Uav& u = uavs_[i];
  u.step.airspeed_mpm = 0;
  if (u.battery_j >= capacity_j_) return;
  double before = u.battery_j;
  double after = std::min(capacity_j_, before + charge_rate_ * minutes);
  u.battery_j = after;
  metrics_.charged_j += after - before;
  if (u.status == UavStatus::kCharging && after >= ready_j_) u.status = UavStatus::kIdle;
  if (after >= capacity_j_ && u.charging) {
    u.charging = false;
    Emit(EventType::kChargeEnd, t + (capacity_j_ - before) / charge_rate_, i, -1, -1, u.pos);
  }
}

void SensingEnv::TakeOff(int i, double t) {
  Uav& u = uavs_[i];
  if (u.charging) {
    u.charging = false;
    Emit(EventType::kChargeEnd, t, i, -1, -1, u.pos);
  }
}

void SensingEnv::DropClosedSensingWaypoints(double t) {
  // A task whose window has closed can no longer be done: the UAV stops flying to it.
  for (int i = 0; i < num_uavs(); ++i) {
    Uav& u = uavs_[i];
    for (size_t k = 0; k < u.route.size();) {
      const Waypoint& w = u.route[k];
      bool hovered = k == 0 && u.hover_left > 0;
      if (w.kind == WaypointKind::kSensing && !hovered && day_->tasks[w.id].window_end <= t) {
        tasks_[w.id].state = TaskState::kExpired;
        Emit(EventType::kSensingExpired, day_->tasks[w.id].window_end, i, -1, w.id, w.pos);
        u.route.erase(u.route.begin() + k);
      } else {
        ++k;
      }
    }
    RefreshFlightStatus(i);
  }
}

void SensingEnv::ExpireClosedTasks(double t_end) {
  for (int j = 0; j < num_tasks(); ++j) {
    if (tasks_[j].state != TaskState::kOpen) continue;
    const SensingTask& task = day_->tasks[j];
    if (task.window_end <= t_end) {
      tasks_[j].state = TaskState::kExpired;
      Emit(EventType::kSensingExpired, task.window_end, -1, -1, j, task.pos);
    }
  }
}

void SensingEnv::FlagTimeouts(double t_end) {
  while (next_deadline_ < by_deadline_.size()) {
    int o = by_deadline_[next_deadline_];
    const SimOrder& order = day_->orders[o];
    if (order.deadline_min > t_end) break;
    ++next_deadline_;
    if (order.release_min > t_end) continue;  // cannot happen with windows >= 0; kept for safety
    OrderInfo& info = orders_[o];
    bool on_time =
        info.state == OrderState::kDelivered && info.delivered_at <= order.deadline_min + kTimeEps;
    if (on_time) continue;
    info.timed_out = true;
    ++metrics_.orders_timed_out;
    // The UAV carrying it at its deadline, if any.
    bool in_flight = info.state == OrderState::kCarried || info.state == OrderState::kDelivered;
    Emit(EventType::kOrderLate, std::max(order.deadline_min, start_), in_flight ? info.uav : -1, o,
         -1, order.pos);
  }
}

void SensingEnv::ReleaseOrders(double t) {
  while (next_release_ < day_->orders.size() && day_->orders[next_release_].release_min <= t) {
    orders_[next_release_].state = OrderState::kPending;
    pending_.push_back(static_cast<int>(next_release_));
    ++next_release_;
  }
}

double SensingEnv::TripEnergy(int o) {
  if (trip_energy_step_[o] != step_) {
    const Vec2 dest = day_->orders[o].pos;
    const double len = dest.Norm();
    double energy = PlanLeg(dest, len).energy_j + PlanLeg(dest * -1.0, len).energy_j;
    if (two_speed_plan_) {
      double fast = FastLeg(dest, len).energy_j + FastLeg(dest * -1.0, len).energy_j;
      if (PlansFast(fast)) energy = fast;
    }
    trip_energy_[o] = energy;
    trip_energy_step_[o] = step_;
  }
  return trip_energy_[o];
}

void SensingEnv::AssignOrders(double t) {
  // FIFO: each idle UAV (in index order) takes the earliest-released pending order whose round
  // trip it can afford; orders it cannot afford stay queued for a fuller UAV.
  for (int i = 0; i < num_uavs() && !pending_.empty(); ++i) {
    Uav& u = uavs_[i];
    if (u.status != UavStatus::kIdle) continue;
    for (size_t k = 0; k < pending_.size(); ++k) {
      int o = pending_[k];
      if (TripEnergy(o) + reserve_j_ > u.battery_j) continue;
      pending_.erase(pending_.begin() + k);
      orders_[o].state = OrderState::kCarried;
      orders_[o].uav = i;
      u.carried = o;
      u.route.clear();
      u.route.push_back({day_->orders[o].pos, WaypointKind::kDelivery, o});
      u.route.push_back({{0, 0}, WaypointKind::kDepot, -1});
      u.status = UavStatus::kDelivering;
      TakeOff(i, t);
      Emit(EventType::kOrderAssigned, t, i, o, -1, u.pos);
      ++state_version_;
      break;
    }
  }
}

void SensingEnv::FinishEpisode() {
  // Tasks not done by the end expire (their windows lie inside the episode).
  for (int j = 0; j < num_tasks(); ++j) {
    TaskInfo& task = tasks_[j];
    if (task.state == TaskState::kOpen || task.state == TaskState::kAssigned) {
      Emit(EventType::kSensingExpired, std::min(day_->tasks[j].window_end, end_), task.uav, -1, j,
           day_->tasks[j].pos);
      task.state = TaskState::kExpired;
    }
  }
}

void SensingEnv::UpdateProfit() {
  const ObjectiveConfig& w = config_.objective;
  metrics_.phi = coverage_.Phi();
  metrics_.sensing_profit = w.w_z * metrics_.phi;
  metrics_.delivery_profit = w.w_o * metrics_.orders_done;
  metrics_.energy_cost = w.w_e * metrics_.energy_j;
  metrics_.profit = metrics_.sensing_profit + metrics_.delivery_profit - metrics_.energy_cost;
}

// ---------------------------------------------------------------------------------------------
// Velocity-controller observation.

void SensingEnv::BuildSpeedObservation(SpeedObservation* obs) const {
  obs->rows = 0;
  obs->uav.clear();
  obs->features.clear();
  const Vec2 wind = wind_mpm();
  const double inv_half = 1.0 / half_size_m_, episode_len = end_ - start_;
  int idle = 0;
  for (const auto& u : uavs_) idle += u.status == UavStatus::kIdle;
  const float pending = static_cast<float>(double(pending_.size()) / num_uavs());
  const float idle_fraction = static_cast<float>(double(idle) / num_uavs());
  for (int i = 0; i < num_uavs(); ++i) {
    const Uav& u = uavs_[i];
    if (u.route.empty() || u.stranded) continue;
    const Waypoint& w = u.route.front();
    Vec2 d = w.pos - u.pos;
    double len = d.Norm(), along = 0, cross = 0;
    if (len > 0) WindComponents(wind, d.x / len, d.y / len, &along, &cross);
    double rest = 0;
    for (size_t k = 1; k < u.route.size(); ++k)
      rest += Distance(u.route[k - 1].pos, u.route[k].pos);
    const double route_margin = PlannedMarginJ(i);
    obs->uav.push_back(i);
    float f[SpeedObservation::kFeatures];
    f[0] = static_cast<float>(len * inv_half);
    f[1] = Clip(len / (v_max_ * dt_), 0, 4);
    f[2] = static_cast<float>(along / v_max_);
    f[3] = static_cast<float>(cross / v_max_);
    f[4] = static_cast<float>(u.battery_j / capacity_j_);
    f[5] = Clip((u.battery_j - reserve_j_ - DirectReturnEnergy(u.pos)) / capacity_j_, -1, 1);
    f[6] = Clip(route_margin / capacity_j_, -1, 1);
    f[7] = u.carried >= 0;
    f[8] =
        u.carried >= 0 ? Clip((day_->orders[u.carried].deadline_min - now_) / 480.0, -1, 1) : 0.f;
    f[9] = w.kind == WaypointKind::kDelivery;
    f[10] = w.kind == WaypointKind::kSensing;
    f[11] = w.kind == WaypointKind::kDepot;
    f[12] = static_cast<float>((now_ - start_) / episode_len);
    f[13] = static_cast<float>(rest * inv_half);
    f[14] = pending;
    f[15] = idle_fraction;
    f[16] = Clip(MarginAtMaxJ(i) / capacity_j_, -1, 1);
    obs->features.insert(obs->features.end(), f, f + SpeedObservation::kFeatures);
    ++obs->rows;
  }
}

}  // namespace tsrl
