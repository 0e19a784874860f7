#pragma once
// The paper's ablation study as a sweep (docs/running.md §11): TSRL, w/o SD and w/o SR trained
// on the same Stage I controller, and w/o VS (TSRL's dispatcher flown at v_max), all evaluated
// on the same test episodes, then
//   ablation.csv  every variant's J and its paired Δ against TSRL with the 95 % interval (over
//                 the training runs too with train_seeds)
//   runtime.csv   the decision time of TSRL and w/o SD per fleet size (the paper's Table 3)

#include <string>
#include <vector>

#include "core/sweep/sweep_folder.h"

namespace tsrl {

struct AblationSetup {
  std::string data, low;  // absolute
  std::string model;      // an existing TSRL train-high folder to reuse, or ""
  std::vector<std::string> configs, sets;
  std::string uavs = "20,25,30", seeds = "0,1,2", split = "test";
  // Training seeds ("0,1,2"; "" = one run each): every trained variant is trained once per seed
  // and the tables are over the runs (docs/methods.md §16). With `model`, it holds seed-<s>.
  std::string train_seeds;
  std::string out_dir;  // absolute
};

// Writes OUT/ablation.yaml, the sweep spec of the study (cell 0 TSRL and w/o VS, cell 1 w/o SD,
// cell 2 w/o SR), and returns its path; an existing one must say the same (UsageError if not). With
// `model`, cell 0's train-high is that folder (a link), checked to hold a TSRL dispatcher.
std::string WriteAblationSpec(const AblationSetup& setup);

struct AblationTables {
  std::string ablation_csv, runtime_csv;
  std::string table;  // for stdout
};
// Reads the three cells' evaluations and writes both tables (atomically) into the sweep folder.
AblationTables WriteAblationTables(const SweepOptions& sweep);

}  // namespace tsrl
