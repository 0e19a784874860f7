#pragma once
// Flight power and the wind triangle (docs/model.md §4, §5).
//
// Every model here has the form P(g, a) = ground_coef * g^2 + AirPower(a), with g the ground
// speed and a the airspeed (m/min), P in J/min:
//   paper:        ground_coef = k1, AirPower(a) = k2 a^3 (the paper's K1|v|^2 + K2|v - w|^3)
//   rotary-wing:  ground_coef = 0,  AirPower(a) = Zeng, Xu & Zhang (2019) at airspeed a.
// So the energy of a straight leg of length d flown at ground speed g is
//   E = d * (ground_coef * g + AirPower(a) / g).

#include "core/config/config.h"
#include "core/sim/types.h"

namespace tsrl {

class EnergyModel {
 public:
  explicit EnergyModel(const EnergyConfig& config);

  double ground_coef() const { return ground_coef_; }
  // The airspeed-dependent part of the power (J/min).
  double AirPower(double airspeed_mpm) const;
  double Power(double ground_mpm, double airspeed_mpm) const {
    return ground_coef_ * ground_mpm * ground_mpm + AirPower(airspeed_mpm);
  }
  // Hovering: ground speed 0, airspeed = the wind speed.
  double HoverPower(double wind_speed_mpm) const { return AirPower(wind_speed_mpm); }

 private:
  EnergyModel() = default;
  EnergyModelKind kind_ = EnergyModelKind::kPaper;
  double ground_coef_ = 0, k2_ = 0;
  // Zeng model constants, in SI (W, m/s).
  double p0_ = 0, pi_ = 0, v0_ = 0, tip_speed_ = 0, parasite_ = 0;
};

// Ground speed along a track when the UAV crabs into the wind: with along-track wind w_a and
// cross-track wind w_c, g = w_a + sqrt(max(0, a^2 - w_c^2)), floored at 0.
inline double GroundSpeed(double airspeed, double wind_along, double wind_cross) {
  double s = airspeed * airspeed - wind_cross * wind_cross;
  double g = wind_along + (s > 0 ? std::sqrt(s) : 0.0);
  return g > 0 ? g : 0.0;
}

// Along- and cross-track components of `wind` for the track direction (ux, uy) (unit vector).
inline void WindComponents(Vec2 wind, double ux, double uy, double* along, double* cross) {
  *along = wind.x * ux + wind.y * uy;
  *cross = -wind.x * uy + wind.y * ux;
}

// Planning estimate for one straight leg: time and energy at `airspeed` under `wind`; infinite
// when the wind stops all progress.
struct LegCost {
  double time_min = 0, energy_j = 0;
};
LegCost EstimateLeg(const EnergyModel& model, Vec2 from, Vec2 to, Vec2 wind, double airspeed,
                    double air_power);

// The same for a leg whose vector `d` and length `len` are already known (hot loops).
inline LegCost EstimateLegVector(double ground_coef, Vec2 d, double len, Vec2 wind, double airspeed,
                                 double air_power) {
  if (len <= 0) return {};
  double along, cross;
  WindComponents(wind, d.x / len, d.y / len, &along, &cross);
  double g = GroundSpeed(airspeed, along, cross);
  if (g <= 1e-9) return {HUGE_VAL, HUGE_VAL};
  double t = len / g;
  return {t, (ground_coef * g * g + air_power) * t};
}

}  // namespace tsrl
