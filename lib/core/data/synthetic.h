#pragma once
// The calibrated synthetic city (docs/deviations.md §1.9): a LaDe-D-format CSV that goes through
// the same parser as the real data.
//
// Orders per day ~ Poisson(data.orders_per_day); acceptance times from a diurnal profile (morning
// peak 09-11, afternoon shoulder 14-16, few before 07 or after 21); courier delay log-normal
// (median data.synthetic.delay_median_min); destinations from a seeded mixture of Gaussian
// clusters around the depot whose radial scale is calibrated by bisection so that the mean
// depot-to-stop distance is data.avg_od_km. Every stop lies inside city.bbox.

#include <cstdint>
#include <string>

#include "core/config/config.h"

namespace tsrl {

struct SyntheticLadeStats {
  int64_t rows = 0;
  LngLat depot;
  double calibrated_mean_km = 0;  // mean distance of the calibration sample
};

// Writes the CSV to `path` (atomically). Deterministic for a given config (data.seed).
// Throws UsageError when avg_od_km cannot be reached inside the bbox.
SyntheticLadeStats WriteSyntheticLade(const Config& config, const std::string& path);

}  // namespace tsrl
