#pragma once
// Geodesy at city scale: haversine distances and the equirectangular projection about the depot.

namespace tsrl {

// Mean Earth radius (IUGG), metres.
inline constexpr double kEarthRadiusM = 6371008.8;

struct LngLat {
  double lng = 0, lat = 0;
};

// Great-circle distance in metres.
double HaversineM(LngLat a, LngLat b);

// Equirectangular projection about an origin: x east, y north, metres.
class Projection {
 public:
  explicit Projection(LngLat origin);
  void ToXY(LngLat p, double* x, double* y) const;
  LngLat ToLngLat(double x, double y) const;
  LngLat origin() const { return origin_; }

 private:
  LngLat origin_;
  double cos_lat0_;
};

}  // namespace tsrl
