#pragma once
// `tsrl preprocess`: LaDe-D rows (real or synthetic) -> the processed city folder (docs/formats.md
// §2, §3).

#include <string>

#include "core/config/config.h"
#include "core/config/run_folder.h"
#include "core/data/city.h"
#include "core/data/report.h"

namespace tsrl {

struct PreprocessOptions {
  std::string lade_path;   // the LaDe-D CSV; empty with `synthetic`
  bool synthetic = false;  // generate the calibrated synthetic city instead
  std::string out_dir;
  Config config;
  RunInfo run;
};

struct PreprocessResult {
  CityMeta meta;
  RowReport report;
  std::string table1;
  std::string split_note;  // set when the day count differs from data.split
  double seconds = 0;
};

// Writes orders.csv, days.csv, meta.yaml, preprocess_report.csv and the provenance files into
// options.out_dir (and synthetic_lade.csv with `synthetic`). Progress and the rejection summary
// go to stderr.
PreprocessResult RunPreprocess(const PreprocessOptions& options);

// The pure part: kept LaDe rows -> city (down-sampling, depot, projection, splits).
struct LadeReadResult;
City BuildCity(LadeReadResult&& rows, const Config& config, int orders_per_day_cap,
               RowReport* report, std::string* split_note);

}  // namespace tsrl
