// tsrl sweep: a grid of config points through the same stages, locally (--jobs), as a Slurm
// array (--emit slurm [--submit]), one cell at a time (--cell I) or collected (--collect).

#include <memory>

#include "commands.h"
#include "sweep_driver.h"

namespace tsrl::cli {

void AddSweep(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    std::string spec, data, low;
    std::string max_cells = std::to_string(kDefaultMaxCells);  // checked as --days is
    SweepDriveFlags flags;
  };
  auto s = std::make_shared<State>();
  auto* app = root.add_subcommand(
      "sweep", "run a grid of config points through the same stages -> sweep.csv");
  app->add_option("--spec", s->spec, "sweep spec YAML (docs/running.md §10)")->required();
  app->add_option("--data", s->data, "city folder (replaces the spec's `data`)");
  app->add_option("--low", s->low, "trained velocity controller (replaces the spec's `low`)");
  app->add_option("--max-cells", s->max_cells,
                  "refuse a spec with more cells than this, counting each cell once per "
                  "training seed (default " +
                      std::to_string(kDefaultMaxCells) + ")");
  AddSweepDriveFlags(app, &s->flags);
  AddCommonOptions(app, &s->common, "sweep folder");
  app->get_option("--out")->required();
  app->callback([run, s] {
    *run = [s] {
      StartCommand("sweep", s->common);
      const auto max_cells = size_t(ParseIntegerIn(s->max_cells, 1, 100000000, "--max-cells"));
      SweepOverrides overrides{s->data, s->low, s->common.configs, s->common.sets, max_cells};
      DriveSweep(s->flags, MakeSweepOptions(LoadSweepSpec(s->spec, overrides), s->common, "sweep"));
    };
  });
}

}  // namespace tsrl::cli
