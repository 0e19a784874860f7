#include "core/util/geo.h"

#include <cmath>

namespace tsrl {

namespace {
constexpr double kDegToRad = M_PI / 180.0;
}

double HaversineM(LngLat a, LngLat b) {
  double phi1 = a.lat * kDegToRad, phi2 = b.lat * kDegToRad;
  double dphi = phi2 - phi1, dlambda = (b.lng - a.lng) * kDegToRad;
  double s = std::sin(dphi / 2), t = std::sin(dlambda / 2);
  double h = s * s + std::cos(phi1) * std::cos(phi2) * t * t;
  return 2 * kEarthRadiusM * std::asin(std::min(1.0, std::sqrt(h)));
}

Projection::Projection(LngLat origin)
    : origin_(origin), cos_lat0_(std::cos(origin.lat * kDegToRad)) {}

void Projection::ToXY(LngLat p, double* x, double* y) const {
  *x = kEarthRadiusM * (p.lng - origin_.lng) * kDegToRad * cos_lat0_;
  *y = kEarthRadiusM * (p.lat - origin_.lat) * kDegToRad;
}

LngLat Projection::ToLngLat(double x, double y) const {
  return {origin_.lng + x / (kEarthRadiusM * kDegToRad * cos_lat0_),
          origin_.lat + y / (kEarthRadiusM * kDegToRad)};
}

}  // namespace tsrl
