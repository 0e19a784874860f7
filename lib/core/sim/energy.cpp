#include "core/sim/energy.h"

namespace tsrl {

const char* UavStatusName(UavStatus s) {
  switch (s) {
    case UavStatus::kIdle:
      return "IDLE";
    case UavStatus::kAssigned:
      return "ASSIGNED";
    case UavStatus::kDelivering:
      return "DELIVERING";
    case UavStatus::kReturning:
      return "RETURNING";
    case UavStatus::kCharging:
      return "CHARGING";
    case UavStatus::kLowBatteryReturn:
      return "LOW_BATTERY_RETURN";
  }
  return "?";
}

EnergyModel::EnergyModel(const EnergyConfig& c) : kind_(c.model) {
  if (kind_ == EnergyModelKind::kPaper) {
    ground_coef_ = c.k1;
    k2_ = c.k2;
    return;
  }
  const RotaryWingConfig& r = c.rotary;
  const double omega_r = r.blade_omega_rad_s * r.rotor_radius_m;
  p0_ = r.profile_drag_coeff / 8 * r.air_density * r.solidity * r.disc_area_m2 * omega_r * omega_r *
        omega_r;
  pi_ = (1 + r.induced_correction) * std::pow(r.weight_n, 1.5) /
        std::sqrt(2 * r.air_density * r.disc_area_m2);
  v0_ = std::sqrt(r.weight_n / (2 * r.air_density * r.disc_area_m2));
  tip_speed_ = r.tip_speed_ms;
  parasite_ = 0.5 * r.fuselage_drag_ratio * r.air_density * r.solidity * r.disc_area_m2;
}

double EnergyModel::AirPower(double a) const {
  if (kind_ == EnergyModelKind::kPaper) return k2_ * a * a * a;
  const double v = a / 60.0;  // m/s
  const double v2 = v * v;
  const double v0_2 = v0_ * v0_;
  const double induced = std::sqrt(std::sqrt(1 + v2 * v2 / (4 * v0_2 * v0_2)) - v2 / (2 * v0_2));
  const double watts =
      p0_ * (1 + 3 * v2 / (tip_speed_ * tip_speed_)) + pi_ * induced + parasite_ * v2 * v;
  return watts * 60.0;  // J/min
}

LegCost EstimateLeg(const EnergyModel& model, Vec2 from, Vec2 to, Vec2 wind, double airspeed,
                    double air_power) {
  Vec2 d = to - from;
  return EstimateLegVector(model.ground_coef(), d, d.Norm(), wind, airspeed, air_power);
}

}  // namespace tsrl
