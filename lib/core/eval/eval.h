#pragma once
// `tsrl eval`: every method x fleet size x day x seed on a city folder -> results.csv,
// summary.csv and optional traces. Runs of independent (method, fleet, day, seed) are spread
// over --threads workers; the tables are identical for any worker count (apart from the
// measured decision times).

#include <memory>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/config/run_folder.h"
#include "core/data/city.h"
#include "core/eval/tables.h"
#include "core/weather/weather.h"

namespace tsrl {

struct EvalOptions {
  std::string data_dir;
  // data_dir as the caller has read it already (tsrl.evaluate: the city its Python policy
  // played), so that the methods play the same days and wind however the folder changes
  // meanwhile: both given, or both null for RunEval to read data_dir.
  std::shared_ptr<const City> city;
  std::shared_ptr<const WeatherSeries> weather;
  // Trained dispatcher folders (--model, repeatable); each one's method comes from its
  // model.yaml and is evaluated, and a learned method named in `baselines` flies the one whose
  // model.yaml names it.
  std::vector<std::string> model_dirs;
  // A folder of trained dispatchers, one per `train-high --method` name (--models runs/hz finds
  // DECO in runs/hz/deco), searched for learned methods not among `model_dirs`.
  std::string models_dir;
  std::vector<std::string> baselines;  // method names (case-insensitive)
  std::string low_dir;                 // velocity controller for methods that use `learned`
  std::string tuned_dir;               // tune-speed folder for methods that use `tuned`
  // Speed controllers overriding every method's default, each evaluated in turn (empty: the
  // method's own). A method flown with another controller is named "<method>+<speed>".
  std::vector<std::string> speeds;
  std::vector<int> uavs;  // empty = uav.count
  DaySplit split = DaySplit::kTest;
  int days = 0;  // first N days of the split; 0 = all
  std::vector<uint64_t> seeds = {0};
  bool sample = false;  // learned dispatchers sample instead of argmax
  // Accept --model / --low folders whose training did not complete (with a warning).
  bool allow_incomplete = false;
  std::string out_dir, trace_dir;
  // What the caller named out_dir with, for the messages that ask for another (tsrl.evaluate:
  // "out=").
  std::string out_option = "--out";
  int threads = 1;
  // Episodes of a method played outside eval (tsrl.evaluate's Python policy) on the same
  // (fleet, day, seed) episodes: summarised and written with the others, after them.
  std::vector<ResultRow> extra_rows;
  Config config;
  RunInfo run;
};

struct EvalResult {
  std::vector<ResultRow> results;
  std::vector<SummaryRow> summary;
  std::string table;  // the readable summary
  double seconds = 0;
};

EvalResult RunEval(const EvalOptions& options);
// What RunEval checks before it plays an episode, throwing the same UsageError: its methods
// (names, --model/--models/--low/--tuned folders, every dispatcher built once) and, when given,
// that out_dir is a folder it may write into. tsrl.evaluate calls it before the Python policy
// plays, so a typo does not cost the policy's episodes.
void CheckEvalInputs(const EvalOptions& options);

}  // namespace tsrl
