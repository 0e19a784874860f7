#include "core/sim/route_planner.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tsrl {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

RoutePlanner::RoutePlanner(const Config& config) : energy_(config.energy) {
  v_max_ = KmhToMpm(config.uav.max_speed_kmh);
  capacity_j_ = config.uav.battery_kj * 1000;
  reserve_j_ = config.uav.reserve_fraction * capacity_j_;
  hover_min_ = config.sensing.duration_min;
  plan_ground_floor_ = config.low.plan_ground_floor_fraction * v_max_;
  range_mode_ = config.low.plan_speed_mode == PlanSpeedMode::kRange;
  set_planning_airspeed(v_max_);
}

void RoutePlanner::set_planning_airspeed(double airspeed_mpm) {
  plan_airspeed_ = std::clamp(airspeed_mpm, 1e-6, v_max_);
  plan_air_power_ = energy_.AirPower(plan_airspeed_);
  vmax_air_power_ = energy_.AirPower(v_max_);
  two_speed_plan_ = range_mode_ && plan_airspeed_ < v_max_;
}

LegCost RoutePlanner::PlanLeg(Vec2 d, double len, Vec2 wind) const {
  if (len <= 0) return {};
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

LegCost RoutePlanner::PlanLeg(Vec2 from, Vec2 to, Vec2 wind) const {
  Vec2 d = to - from;
  return PlanLeg(d, d.Norm(), wind);
}

LegCost RoutePlanner::FastLeg(Vec2 d, double len, Vec2 wind) const {
  return EstimateLegVector(energy_.ground_coef(), d, len, wind, v_max_, vmax_air_power_);
}

double RoutePlanner::RoundTripEnergy(Vec2 dest, Vec2 wind) const {
  const double len = dest.Norm();
  double energy = PlanLeg(dest, len, wind).energy_j + PlanLeg(dest * -1.0, len, wind).energy_j;
  if (two_speed_plan_) {
    double fast = FastLeg(dest, len, wind).energy_j + FastLeg(dest * -1.0, len, wind).energy_j;
    if (PlansFast(fast)) energy = fast;
  }
  return energy;
}

void RoutePlanner::PlanRoute(const UavState& u, double now, Vec2 wind, RoutePlan* plan) const {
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
  double t[2] = {now, now}, energy[2] = {0, 0}, length = 0;
  plan->depart_time[0][0] = plan->depart_time[1][0] = now;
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
      LegCost leg = f == 0 ? PlanLeg(d, len, wind) : FastLeg(d, len, wind);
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
  plan->wind = wind;
  plan->hover_energy = hover_power * hover_min_;
}

Insertion RoutePlanner::CheapestInsertion(const UavState& uav, const RoutePlan& plan,
                                          const SensingTask& task) const {
  const Vec2 target = task.pos;
  Insertion out;
  // The position that adds the least distance (ties: the earliest).
  double best_added = kInf, best_in = 0, best_out = 0;
  double d_prev = Distance(plan.points[plan.first_insert], target);
  out.direct_m = plan.first_insert == 0 ? d_prev : Distance(plan.points[0], target);
  for (int p = plan.first_insert; p + 1 < plan.num_points; ++p) {
    double d_next = Distance(target, plan.points[p + 1]);
    double a = d_prev + d_next - plan.leg_length[p];
    if (a < best_added) {
      best_added = a;
      out.position = p;
      best_in = d_prev;
      best_out = d_next;
    }
    d_prev = d_next;
  }
  out.added_m = best_added;
  const int best = out.position;
  if (best < 0) return out;
  const Vec2 wind = plan.wind;
  const Vec2 d_in = target - plan.points[best], d_out = plan.points[best + 1] - target;
  auto cost_with = [&](int f, double* arrival) {
    LegCost in = f == 0 ? PlanLeg(d_in, best_in, wind) : FastLeg(d_in, best_in, wind);
    LegCost back = f == 0 ? PlanLeg(d_out, best_out, wind) : FastLeg(d_out, best_out, wind);
    *arrival = plan.depart_time[f][best] + in.time_min;
    return plan.total[f] - plan.leg_energy[f][best] + in.energy_j + back.energy_j +
           plan.hover_energy;
  };
  double arrival;
  double energy = cost_with(0, &arrival);
  if (two_speed_plan_) {
    double fast_arrival, fast = cost_with(1, &fast_arrival);
    if (PlansFast(fast)) energy = fast, arrival = fast_arrival;
  }
  out.feasible = energy + reserve_j_ <= uav.battery_j && arrival < task.window_end;
  return out;
}

DepotInsertion RoutePlanner::CostDepotInsertion(const SensingTask& task, double now,
                                                Vec2 wind) const {
  const double hover = energy_.HoverPower(wind.Norm()) * hover_min_;
  const Vec2 t = task.pos;
  const double d = t.Norm();
  LegCost out = PlanLeg(t, d, wind), back = PlanLeg(t * -1.0, d, wind);
  if (two_speed_plan_) {
    LegCost fast_out = FastLeg(t, d, wind), fast_back = FastLeg(t * -1.0, d, wind);
    if (PlansFast(fast_out.energy_j + fast_back.energy_j + hover)) out = fast_out, back = fast_back;
  }
  return {d, out.energy_j + back.energy_j + hover, now + out.time_min};
}

double RoutePlanner::PlannedMarginJ(const UavState& u, Vec2 wind) const {
  if (u.route.empty()) return 0;
  double slow = 0, fast = 0;
  for (size_t k = 0; k < u.route.size(); ++k) {
    Vec2 from = k == 0 ? u.pos : u.route[k - 1].pos;
    Vec2 d = u.route[k].pos - from;
    double len = d.Norm();
    slow += PlanLeg(d, len, wind).energy_j;
    if (two_speed_plan_) fast += FastLeg(d, len, wind).energy_j;
  }
  double energy = two_speed_plan_ && PlansFast(fast) ? fast : slow;
  // A leg the wind blocks costs "everything": report a full battery short, not -infinity.
  return std::max(u.battery_j - reserve_j_ - energy, -capacity_j_);
}

double RoutePlanner::MarginAtMaxJ(const UavState& u, Vec2 wind) const {
  if (u.route.empty()) return 0;
  double energy =
      EstimateLeg(energy_, u.pos, u.route.front().pos, wind, v_max_, vmax_air_power_).energy_j;
  for (size_t k = 1; k < u.route.size(); ++k)
    energy +=
        EstimateLeg(energy_, u.route[k - 1].pos, u.route[k].pos, wind, v_max_, vmax_air_power_)
            .energy_j;
  return std::max(u.battery_j - reserve_j_ - energy, -capacity_j_);
}

}  // namespace tsrl
