#include "core/sim/env.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <type_traits>

namespace tsrl {

namespace {

constexpr double kTimeEps = 1e-9;

std::atomic<uint64_t> g_next_state_version{1};
uint64_t NextStateVersion() { return g_next_state_version.fetch_add(1, std::memory_order_relaxed); }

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
      planner_(config),
      scales_(FeatureScales::FromConfig(config)),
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

  const int n = config.uav.count, max_route = config.sensing.count + 2;
  uavs_.resize(n);
  for (auto& u : uavs_) u.route.reserve(max_route);
  apply_scratch_.Reserve(max_route);
  tasks_.resize(config.sensing.count);
}

void SensingEnv::Reset(const DayScenario& day) {
  day_ = &day;
  if (static_cast<int>(day.tasks.size()) != num_tasks())
    throw std::invalid_argument(
        "scenario has " + std::to_string(day.tasks.size()) +
        " sensing tasks, the config says sensing.count = " + std::to_string(num_tasks()));
  step_ = 0;
  now_ = start_;
  state_version_ = NextStateVersion();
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

void SensingEnv::SaveState(ByteWriter* out) const {
  out->Put<uint32_t>(0x5e57a7e1);  // a tag, so a buffer of something else is caught early
  out->Put<int32_t>(step_);
  out->Put(now_);
  out->Put<uint64_t>(uavs_.size());
  for (const UavState& u : uavs_) {
    out->Put(u.pos);
    out->Put(u.battery_j);
    out->Put(u.status);
    out->Put<int32_t>(u.carried);
    out->PutVector(u.route);
    out->Put(u.hover_left);
    out->Put(u.charging);
    out->Put(u.stranded);
    out->Put(u.step);
  }
  out->PutVector(orders_);
  out->PutVector(tasks_);
  out->PutVector(pending_);
  out->Put<uint64_t>(next_release_);
  out->Put<uint64_t>(next_deadline_);
  out->Put(metrics_);
  coverage_.SaveState(out);
}

void SensingEnv::LoadState(const DayScenario& day, ByteReader* in) {
  Reset(day);  // the scenario's derived state (deadline order, caches); the rest is overwritten
  if (in->Get<uint32_t>() != 0x5e57a7e1) in->Fail();
  step_ = in->Get<int32_t>();
  now_ = in->Get<double>();
  if (in->Get<uint64_t>() != uavs_.size()) in->Fail();
  for (UavState& u : uavs_) {
    u.pos = in->Get<Vec2>();
    u.battery_j = in->Get<double>();
    u.status = in->Get<UavStatus>();
    u.carried = in->Get<int32_t>();
    u.route = in->GetVector<Waypoint>();
    u.route.reserve(config_.sensing.count + 2);
    u.hover_left = in->Get<double>();
    u.charging = in->Get<bool>();
    u.stranded = in->Get<bool>();
    u.step = in->Get<UavStepStats>();
  }
  orders_ = in->GetVector<OrderInfo>();
  tasks_ = in->GetVector<TaskInfo>();
  pending_ = in->GetVector<int>();
  next_release_ = in->Get<uint64_t>();
  next_deadline_ = in->Get<uint64_t>();
  metrics_ = in->Get<EpisodeMetrics>();
  coverage_.LoadState(in);
  if (orders_.size() != day.orders.size() || tasks_.size() != day.tasks.size() || step_ < 0 ||
      step_ > num_steps_)
    in->Fail();
  state_version_ = NextStateVersion();
}

void SensingEnv::CopyStateFrom(const SensingEnv& live, const DayScenario& day) {
  if (this == &live)
    throw std::invalid_argument("CopyStateFrom: an environment is not its own fork");
  const size_t known = live.next_release_;
  if (day.tasks.size() != live.tasks_.size() || day.orders.size() < known ||
      day.wind_mpm.size() < static_cast<size_t>(live.step_ + 1) ||
      uavs_.size() != live.uavs_.size())
    throw std::invalid_argument("CopyStateFrom: the fork's day does not extend the live one's");
  day_ = &day;
  sink_ = nullptr;
  planner_.set_planning_airspeed(live.planner_.planning_airspeed_mpm());
  step_ = live.step_;
  now_ = live.now_;
  uavs_ = live.uavs_;  // element-wise: the routes keep their capacity
  tasks_ = live.tasks_;
  pending_ = live.pending_;
  coverage_ = live.coverage_;
  metrics_ = live.metrics_;
  metrics_.orders_total = static_cast<int>(day.orders.size());
  // The released orders keep their state; this day's later ones are not released yet.
  const size_t n_orders = day.orders.size();
  orders_.assign(live.orders_.begin(), live.orders_.begin() + known);
  orders_.resize(n_orders);
  next_release_ = known;
  trip_energy_.assign(n_orders, 0);
  trip_energy_step_.assign(n_orders, -1);
  // Deadlines in this day's order. FlagTimeouts has handled every deadline up to now (the last
  // micro step's end, or the episode start), and no unreleased order's deadline is that early.
  by_deadline_.resize(n_orders);
  for (size_t o = 0; o < n_orders; ++o) by_deadline_[o] = static_cast<int>(o);
  std::stable_sort(by_deadline_.begin(), by_deadline_.end(), [&](int a, int b) {
    return day.orders[a].deadline_min < day.orders[b].deadline_min;
  });
  next_deadline_ = 0;
  while (next_deadline_ < n_orders && day.orders[by_deadline_[next_deadline_]].deadline_min <= now_)
    ++next_deadline_;
  state_version_ = NextStateVersion();
}

namespace {

// FNV-1a over values, each by its bytes (no padding: scalars only).
class Digest {
 public:
  template <class T>
  void Add(T value) {
    static_assert(std::is_arithmetic_v<T> || std::is_enum_v<T>);
    const auto* p = reinterpret_cast<const unsigned char*>(&value);
    for (size_t i = 0; i < sizeof(T); ++i) h_ = (h_ ^ p[i]) * 0x100000001b3ull;
  }
  void Add(Vec2 v) {
    Add(v.x);
    Add(v.y);
  }
  uint64_t value() const { return h_; }

 private:
  uint64_t h_ = 0xcbf29ce484222325ull;
};

}  // namespace

uint64_t SensingEnv::StateDigest() const {
  Digest d;
  d.Add(step_);
  d.Add(now_);
  for (const UavState& u : uavs_) {
    d.Add(u.pos);
    d.Add(u.battery_j);
    d.Add(u.status);
    d.Add(u.carried);
    d.Add(u.route.size());
    for (const Waypoint& w : u.route) {
      d.Add(w.pos);
      d.Add(w.kind);
      d.Add(w.id);
    }
    d.Add(u.hover_left);
    d.Add(u.charging);
    d.Add(u.stranded);
    const UavStepStats& st = u.step;
    for (double x : {st.airspeed_mpm, st.groundspeed_mpm, st.flight_min, st.energy_j, st.distance_m,
                     st.coverage_gain})
      d.Add(x);
    for (int x : {st.delivered, st.delivered_late, st.sensed, st.expired}) d.Add(x);
    d.Add(st.forced_return);
  }
  d.Add(orders_.size());
  for (const OrderInfo& o : orders_) {
    d.Add(o.state);
    d.Add(o.delivered_at);
    d.Add(o.uav);
    d.Add(o.timed_out);
  }
  for (const TaskInfo& t : tasks_) {
    d.Add(t.state);
    d.Add(t.uav);
  }
  for (int o : pending_) d.Add(o);
  d.Add(next_release_);
  d.Add(next_deadline_);
  d.Add(metrics_.profit);
  d.Add(metrics_.energy_j);
  d.Add(metrics_.orders_done);
  d.Add(metrics_.sensing_done);
  d.Add(coverage_.Phi());
  return d.value();
}

void SensingEnv::KnownSoFar(DayScenario* out) const {
  out->date = day_->date;
  out->seed = day_->seed;
  out->depot = day_->depot;
  out->orders.assign(day_->orders.begin(), day_->orders.begin() + next_release_);
  out->tasks.assign(day_->tasks.begin(), day_->tasks.end());
  const size_t steps = std::min<size_t>(step_ + 1, day_->wind_mpm.size());
  out->wind_mpm.assign(day_->wind_mpm.begin(), day_->wind_mpm.begin() + steps);
  out->wind_ms.assign(day_->wind_ms.begin(),
                      day_->wind_ms.begin() + std::min(steps, day_->wind_ms.size()));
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

double SensingEnv::TotalTargetDistance() const {
  double sum = 0;
  for (const auto& u : uavs_)
    if (!u.route.empty()) sum += Distance(u.pos, u.route.front().pos);
  return sum;
}

// ---------------------------------------------------------------------------------------------
// Dispatch: observation, masks and insertion (docs/model.md §8; costing is the planner's).

void SensingEnv::BuildDispatchObservation(DispatchObservation* obs) const {
  const int n = num_uavs(), m = num_tasks();
  if (obs->num_uavs != n || obs->num_tasks != m || obs->uav.size() != size_t(n) * obs->kUavFeatures)
    obs->Resize(n, m);
  obs->time_min = now_;
  obs->decision = 0;
  obs->any_valid = false;
  const Vec2 wind = wind_mpm();

  int active = 0;
  for (int j = 0; j < m; ++j) {
    const SensingTask& t = day_->tasks[j];
    bool is_active = TaskActive(j);
    active += is_active;
    obs->task_mask[j] = is_active;
    const double gain = tasks_[j].state == TaskState::kDone
                            ? 0.0
                            : coverage_.Gain(coverage_.Cell(t.lnglat, now_ - start_));
    EncodeTaskRow(scales_, t, now_, gain, &obs->task[size_t(j) * obs->kTaskFeatures]);
  }

  // Every idle UAV sits at the depot with the same virtual route, so their insertions differ
  // only in the battery check: the round trips are costed once, on the first idle UAV.
  bool depot_costed = false;
  double battery_sum = 0;
  int busy = 0;
  RoutePlan& plan = obs->route_plan;
  for (int i = 0; i < n; ++i) {
    const UavState& u = uavs_[i];
    if (CanTakeSensing(u.status) && u.route.empty() && !depot_costed) {
      for (int j = 0; j < m; ++j)
        if (obs->task_mask[j])
          obs->depot_insertions[j] = planner_.CostDepotInsertion(day_->tasks[j], now_, wind);
      depot_costed = true;
    }
    planner_.PlanRoute(u, now_, wind, &plan);
    battery_sum += u.battery_j / capacity_j_;
    busy += !IsLanded(u.status);
    const bool uav_valid = FillPairRow(i, obs, &plan);
    obs->pair_mask[size_t(i) * (m + 1)] = uav_valid;
    obs->uav_mask[i] = uav_valid;
    obs->any_valid |= uav_valid;
    obs->carrying[i] = u.carried >= 0;
    const SimOrder* carried = u.carried >= 0 ? &day_->orders[u.carried] : nullptr;
    EncodeUavRow(scales_, u, plan, carried, now_, &obs->uav[size_t(i) * obs->kUavFeatures]);
  }
  obs->state_version = state_version_;

  GlobalInputs g;
  g.now = now_;
  g.wind_mpm = wind;
  g.pending_orders = static_cast<int>(pending_.size());
  g.active_tasks = active;
  g.busy_uavs = busy;
  g.battery_fraction_sum = battery_sum;
  g.phi = coverage_.Phi();
  g.phi_max = coverage_.PhiMax(config_.sensing.count);
  EncodeGlobal(scales_, g, obs->global.data());
}

bool SensingEnv::FillPairRow(int i, DispatchObservation* obs, RoutePlan* plan) const {
  const int m = num_tasks();
  const UavState& u = uavs_[i];
  uint8_t* pair = &obs->pair_mask[size_t(i) * (m + 1)];
  float* added_row = &obs->added_distance_m[size_t(i) * m];
  float* dist_row = &obs->distance_m[size_t(i) * m];
  int* pos_row = &obs->insert_position[size_t(i) * m];
  bool uav_valid = false;
  const bool eligible = CanTakeSensing(u.status);
  if (eligible && u.route.empty()) {  // idle at the depot: a round trip to the task
    for (int j = 0; j < m; ++j) {
      const SensingTask& task = day_->tasks[j];
      const DepotInsertion& ins = obs->depot_insertions[j];
      bool ok = obs->task_mask[j] && planner_.DepotInsertionFeasible(ins, task, u.battery_j);
      pair[j + 1] = ok;
      pos_row[j] = ok ? 0 : -1;
      added_row[j] = ok ? static_cast<float>(2 * ins.distance) : 0.f;
      dist_row[j] = static_cast<float>(obs->task_mask[j] ? ins.distance : task.pos.Norm());
      uav_valid |= ok;
    }
    return uav_valid;
  }
  for (int j = 0; j < m; ++j) {
    pair[j + 1] = 0;
    pos_row[j] = -1;
    added_row[j] = 0.f;
    if (!eligible || !obs->task_mask[j]) {
      dist_row[j] = static_cast<float>(Distance(u.pos, day_->tasks[j].pos));
      continue;
    }
    Insertion ins = planner_.CheapestInsertion(u, *plan, day_->tasks[j]);
    dist_row[j] = static_cast<float>(ins.direct_m);
    if (ins.feasible) {
      pair[j + 1] = 1;
      pos_row[j] = ins.position;
      added_row[j] = static_cast<float>(ins.added_m);
      uav_valid = true;
    }
  }
  return uav_valid;
}

int SensingEnv::InsertionPosition(int i, int j, RoutePlan* scratch) const {
  if (!CanTakeSensing(uavs_[i].status) || !TaskActive(j)) return -1;
  planner_.PlanRoute(uavs_[i], now_, wind_mpm(), scratch);
  Insertion ins = planner_.CheapestInsertion(uavs_[i], *scratch, day_->tasks[j]);
  return ins.feasible ? ins.position : -1;
}

bool SensingEnv::IsValidPair(int i, int j) const {
  if (i < 0 || i >= num_uavs() || j < 0 || j >= num_tasks()) return false;
  RoutePlan scratch;
  scratch.Reserve(config_.sensing.count + 2);
  return InsertionPosition(i, j, &scratch) >= 0;
}

void SensingEnv::ApplyDispatch(MacroAction a, const DispatchObservation* planned) {
  if (a.task == MacroAction::kNoTask) return;
  const int i = a.uav, j = a.task;
  if (i < 0 || i >= num_uavs() || j < 0 || j >= num_tasks())
    throw std::invalid_argument("macro action out of range");
  const bool fresh = planned && planned->state_version == state_version_ &&
                     planned->num_uavs == num_uavs() && planned->num_tasks == num_tasks();
  const int position = fresh ? planned->insert_position[size_t(i) * num_tasks() + j]
                             : InsertionPosition(i, j, &apply_scratch_);
  if (position < 0)
    throw std::invalid_argument("invalid macro action (uav " + std::to_string(i) + ", task " +
                                std::to_string(j) + "): the mask does not allow it");
  UavState& u = uavs_[i];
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
  state_version_ = NextStateVersion();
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
    UavState& u = uavs_[i];
    u.step = {};
    if (!u.route.empty() && !u.stranded) CheckForcedReturn(i, t0);
  }
  for (int i = 0; i < num_uavs(); ++i) {
    UavState& u = uavs_[i];
    if (u.route.empty()) {
      Charge(i, t0, dt_);
      continue;
    }
    if (u.stranded) continue;
    double a = airspeed_mpm[i];
    if (!(a >= 0)) a = 0;  // also NaN
    Fly(i, std::min(a, v_max_), t0);
    metrics_.flight_min += u.step.flight_min;
  }
  ExpireClosedTasks(t1);
  FlagTimeouts(t1);
  ++step_;
  now_ = t1;
  state_version_ = NextStateVersion();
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
  UavState& u = uavs_[i];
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
  UavState& u = uavs_[i];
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
  UavState& u = uavs_[i];
  u.step.airspeed_mpm = a;
  const Vec2 wind = wind_mpm();
  const EnergyModel& energy = planner_.energy_model();
  const double air_power = energy.AirPower(a);
  const double hover_power = energy.HoverPower(wind.Norm());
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
    double power = energy.ground_coef() * g * g + air_power;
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
  UavState& u = uavs_[i];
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
  UavState& u = uavs_[i];
  tasks_[task].state = TaskState::kDone;
  ++metrics_.sensing_done;
  ++u.step.sensed;
  const double phi_before = coverage_.Phi();
  coverage_.Add(coverage_.Cell(day_->tasks[task].lnglat, t - start_));
  u.step.coverage_gain += coverage_.Phi() - phi_before;
  Emit(EventType::kSensingDone, t, i, -1, task, day_->tasks[task].pos);
  u.route.erase(u.route.begin());
  RefreshFlightStatus(i);
  CheckForcedReturn(i, t);
}

void SensingEnv::RefreshFlightStatus(int i) {
  UavState& u = uavs_[i];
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
  UavState& u = uavs_[i];
  if (u.route.empty() || u.status == UavStatus::kLowBatteryReturn) return false;
  // 1 J of slack keeps rounding from forcing home a UAV that flew exactly as planned.
  if (u.battery_j + 1.0 >= reserve_j_ + planner_.DirectReturnEnergy(u.pos, wind_mpm()))
    return false;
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
  UavState& u = uavs_[i];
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
  UavState& u = uavs_[i];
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
  UavState& u = uavs_[i];
  if (u.charging) {
    u.charging = false;
    Emit(EventType::kChargeEnd, t, i, -1, -1, u.pos);
  }
}

void SensingEnv::DropClosedSensingWaypoints(double t) {
  // A task whose window has closed can no longer be done: the UAV stops flying to it.
  for (int i = 0; i < num_uavs(); ++i) {
    UavState& u = uavs_[i];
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
    trip_energy_[o] = planner_.RoundTripEnergy(day_->orders[o].pos, wind_mpm());
    trip_energy_step_[o] = step_;
  }
  return trip_energy_[o];
}

void SensingEnv::AssignOrders(double t) {
  // FIFO: each idle UAV (in index order) takes the earliest-released pending order whose round
  // trip it can afford; orders it cannot afford stay queued for a fuller UAV.
  for (int i = 0; i < num_uavs() && !pending_.empty(); ++i) {
    UavState& u = uavs_[i];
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
      state_version_ = NextStateVersion();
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

void SensingEnv::BuildSpeedObservation(SpeedObservation* obs, bool features) const {
  obs->rows = 0;
  obs->uav.clear();
  obs->features.clear();
  if (!features) {
    for (int i = 0; i < num_uavs(); ++i)
      if (!uavs_[i].route.empty() && !uavs_[i].stranded) {
        obs->uav.push_back(i);
        ++obs->rows;
      }
    return;
  }
  SpeedRowInputs in;
  in.now = now_;
  in.wind_mpm = wind_mpm();
  int idle = 0;
  for (const auto& u : uavs_) idle += u.status == UavStatus::kIdle;
  in.pending_per_uav = static_cast<float>(double(pending_.size()) / num_uavs());
  in.idle_fraction = static_cast<float>(double(idle) / num_uavs());
  float row[speed_col::kCount];
  for (int i = 0; i < num_uavs(); ++i) {
    const UavState& u = uavs_[i];
    if (u.route.empty() || u.stranded) continue;
    in.carried = u.carried >= 0 ? &day_->orders[u.carried] : nullptr;
    in.route_margin_j = planner_.PlannedMarginJ(u, in.wind_mpm);
    in.return_energy_j = planner_.DirectReturnEnergy(u.pos, in.wind_mpm);
    in.margin_at_max_j = planner_.MarginAtMaxJ(u, in.wind_mpm);
    EncodeSpeedRow(scales_, u, in, row);
    obs->uav.push_back(i);
    obs->features.insert(obs->features.end(), row, row + speed_col::kCount);
    ++obs->rows;
  }
}

}  // namespace tsrl
