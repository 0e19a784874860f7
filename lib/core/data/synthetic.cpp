#include "core/data/synthetic.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <vector>

#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/rng.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

// Relative order intensity per local hour.
constexpr double kHourlyIntensity[24] = {
    0.02, 0.01, 0.01, 0.01, 0.02, 0.05, 0.15,   // 00-06: few before 07
    0.45, 1.10, 2.00, 2.10, 1.70,               // 07-11: morning peak 09-11
    1.00, 1.05, 1.45, 1.50, 1.15,               // 12-16: afternoon shoulder 14-16
    0.90, 0.70, 0.50, 0.35, 0.12, 0.04, 0.02};  // 17-23: few after 21

struct Cluster {
  double dir_x, dir_y, radius;  // unscaled centre offset from the depot
  double weight;
};

class DestinationSampler {
 public:
  DestinationSampler(const Config& c, LngLat depot, uint64_t seed)
      : proj_(depot),
        bbox_(c.city.bbox),
        spread_m_(c.data.synthetic.cluster_spread * c.data.avg_od_km * 1000) {
    proj_.ToXY({bbox_.lng_min, bbox_.lat_min}, &x_min_, &y_min_);
    proj_.ToXY({bbox_.lng_max, bbox_.lat_max}, &x_max_, &y_max_);
    Rng rng(seed);
    double total = 0;
    for (int k = 0; k < c.data.synthetic.clusters; ++k) {
      double theta = rng.Uniform(0, 2 * M_PI);
      Cluster cl{std::cos(theta), std::sin(theta), rng.Uniform(0.2, 1.8) * c.data.avg_od_km * 1000,
                 rng.Uniform(0.5, 1.5)};
      total += cl.weight;
      clusters_.push_back(cl);
    }
    double acc = 0;
    for (auto& cl : clusters_) cumulative_.push_back(acc += cl.weight / total);
  }

  void set_scale(double s) { scale_ = s; }

  // Centre of cluster k at the current scale, kept inside the bbox (2 % margin).
  void Centre(int k, double* x, double* y) const {
    const Cluster& cl = clusters_[k];
    double mx = 0.02 * (x_max_ - x_min_), my = 0.02 * (y_max_ - y_min_);
    *x = std::clamp(cl.dir_x * cl.radius * scale_, x_min_ + mx, x_max_ - mx);
    *y = std::clamp(cl.dir_y * cl.radius * scale_, y_min_ + my, y_max_ - my);
  }

  LngLat Sample(Rng& rng, double* dist_m) const {
    double u = rng.Uniform();
    int k = static_cast<int>(std::lower_bound(cumulative_.begin(), cumulative_.end(), u) -
                             cumulative_.begin());
    k = std::min<int>(k, clusters_.size() - 1);
    double cx, cy;
    Centre(k, &cx, &cy);
    for (int attempt = 0;; ++attempt) {
      double x = cx + spread_m_ * rng.Normal(), y = cy + spread_m_ * rng.Normal();
      LngLat p = proj_.ToLngLat(x, y);
      if (bbox_.Contains(p) || attempt == 200) {
        if (!bbox_.Contains(p)) p = proj_.ToLngLat(cx, cy);  // centre is always inside
        proj_.ToXY(p, &x, &y);
        *dist_m = std::hypot(x, y);
        return p;
      }
    }
  }

  // Mean distance of a fixed calibration sample (common random numbers across scales).
  double CalibrationMean(uint64_t seed, int n) const {
    Rng rng(seed);
    double sum = 0, d;
    for (int i = 0; i < n; ++i) {
      Sample(rng, &d);
      sum += d;
    }
    return sum / n;
  }

 private:
  Projection proj_;
  Bbox bbox_;
  double spread_m_;
  double x_min_, y_min_, x_max_, y_max_;
  std::vector<Cluster> clusters_;
  std::vector<double> cumulative_;
  double scale_ = 1;
};

std::string FormatLadeTime(Date ds, double minutes) {
  int64_t m = static_cast<int64_t>(std::floor(minutes));
  int64_t day_offset = m >= 0 ? m / 1440 : -((-m + 1439) / 1440);
  int rest = static_cast<int>(m - day_offset * 1440);
  int y, mo, d;
  YmdFromDate(ds + static_cast<int>(day_offset), &y, &mo, &d);
  return fmt::format("{:02d}-{:02d} {:02d}:{:02d}:00", mo, d, rest / 60, rest % 60);
}

// The city column as a CSV field: quoted when the name holds a comma or a quote (the config
// refuses control characters, which no CSV field can hold).
std::string CityField(const std::string& name) { return CsvLine().Add(name).text(); }

}  // namespace

SyntheticLadeStats WriteSyntheticLade(const Config& c, const std::string& path) {
  const std::string city = CityField(c.city.name);  // before the calibration's seconds
  SyntheticLadeStats stats;
  const uint64_t base = c.data.seed;
  Rng rng(DeriveSeed(base, {HashString("synthetic-city")}));

  // Depot near the bbox centre.
  LngLat centre = c.city.bbox.Centre();
  double half_lng = (c.city.bbox.lng_max - c.city.bbox.lng_min) / 2;
  double half_lat = (c.city.bbox.lat_max - c.city.bbox.lat_min) / 2;
  LngLat depot{centre.lng + c.data.synthetic.depot_jitter * half_lng * rng.Uniform(-1, 1),
               centre.lat + c.data.synthetic.depot_jitter * half_lat * rng.Uniform(-1, 1)};
  if (c.city.depot) depot = *c.city.depot;
  stats.depot = depot;

  // Calibrate the radial scale so the mean depot-to-stop distance hits the target.
  DestinationSampler sampler(c, depot, DeriveSeed(base, {HashString("clusters")}));
  const double target_m = c.data.avg_od_km * 1000;
  const uint64_t calib_seed = DeriveSeed(base, {HashString("calibration")});
  constexpr int kCalibration = 20000;
  double lo = 0, hi = 1;
  auto mean_at = [&](double s) {
    sampler.set_scale(s);
    return sampler.CalibrationMean(calib_seed, kCalibration);
  };
  while (mean_at(hi) < target_m && hi < 64) hi *= 2;
  if (mean_at(hi) < 0.99 * target_m)
    throw UsageError("data.avg_od_km = " + FormatDouble(c.data.avg_od_km) +
                     " km cannot be reached inside city.bbox from the depot (at most " +
                     FormatFixed(mean_at(hi) / 1000, 2) + " km)");
  if (mean_at(lo) > target_m)
    throw UsageError("data.avg_od_km = " + FormatDouble(c.data.avg_od_km) +
                     " km is below what data.synthetic.cluster_spread allows; lower the spread");
  for (int it = 0; it < 40; ++it) {
    double mid = (lo + hi) / 2;
    (mean_at(mid) < target_m ? lo : hi) = mid;
  }
  stats.calibrated_mean_km = mean_at((lo + hi) / 2) / 1000;

  // Hour-of-day sampling table.
  double cumulative[24], acc = 0, total = 0;
  for (double w : kHourlyIntensity) total += w;
  for (int h = 0; h < 24; ++h) cumulative[h] = (acc += kHourlyIntensity[h] / total);

  AtomicFileWriter out(path);
  out.Write(
      "order_id,region_id,city,courier_id,lng,lat,aoi_id,aoi_type,accept_time,accept_gps_time,"
      "accept_gps_lng,accept_gps_lat,delivery_time,delivery_gps_time,delivery_gps_lng,"
      "delivery_gps_lat,ds\n");
  std::string chunk;
  int64_t order_id = 1000000;
  Projection depot_proj(depot);
  for (Date day = c.city.start_date; day <= c.city.end_date; day = day + 1) {
    Rng day_rng(DeriveSeed(base, {HashString("synthetic-day"), static_cast<uint64_t>(day.days)}));
    int64_t n = day_rng.Poisson(c.data.orders_per_day);
    int y, mo, d;
    YmdFromDate(day, &y, &mo, &d);
    for (int64_t i = 0; i < n; ++i) {
      double u = day_rng.Uniform();
      int hour = static_cast<int>(std::lower_bound(cumulative, cumulative + 24, u) - cumulative);
      hour = std::min(hour, 23);
      double accept_min = hour * 60 + std::floor(day_rng.Uniform() * 60);
      double delay = std::max(1.0, std::round(day_rng.LogNormal(c.data.synthetic.delay_median_min,
                                                                c.data.synthetic.delay_sigma)));
      double dist;
      LngLat stop = sampler.Sample(day_rng, &dist);
      // The courier accepts the parcel at the station: GPS a few tens of metres off the depot.
      LngLat gps = depot_proj.ToLngLat(30 * day_rng.Normal(), 30 * day_rng.Normal());
      const std::string accept = FormatLadeTime(day, accept_min);
      const std::string delivery = FormatLadeTime(day, accept_min + delay);
      int courier = 1 + static_cast<int>(day_rng.UniformInt(60));
      // aoi_type is drawn before aoi_id, as the cities written so far had them.
      const int aoi_type = static_cast<int>(day_rng.UniformInt(16));
      const int aoi_id = static_cast<int>(day_rng.UniformInt(5000));
      fmt::format_to(std::back_inserter(chunk),
                     "{},1,{},{},{:.5f},{:.5f},{},{},{},{},{:.5f},{:.5f},{},{},{:.5f},{:.5f},"
                     "{:02d}{:02d}\n",
                     order_id++, city, courier, stop.lng, stop.lat, aoi_id, aoi_type, accept,
                     accept, gps.lng, gps.lat, delivery, delivery, stop.lng, stop.lat, mo, d);
      ++stats.rows;
    }
    if (chunk.size() > (1 << 20)) {
      out.Write(chunk);
      chunk.clear();
    }
  }
  out.Write(chunk);
  out.Commit();
  return stats;
}

}  // namespace tsrl
