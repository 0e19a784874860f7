// tsrl features: the named observation columns every network reads (docs/model.md §13).

#include <cstdio>
#include <memory>

#include "commands.h"
#include "core/sim/feature_columns.h"

namespace tsrl::cli {

namespace {

void PrintTable(const char* title, std::span<const FeatureColumn> columns) {
  std::printf("%s (%zu columns)\n", title, columns.size());
  for (size_t i = 0; i < columns.size(); ++i)
    std::printf("  %2zu  %-26s %-30s %s\n", i, columns[i].name, columns[i].scale,
                columns[i].meaning);
  std::printf("\n");
}

}  // namespace

void AddFeatures(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    bool markdown = false;
  };
  auto s = std::make_shared<State>();
  auto* app = root.add_subcommand(
      "features", "list the observation columns (name, scale, meaning) the networks read");
  app->add_flag("--markdown", s->markdown, "print the tables of docs/model.md section 13");
  AddCommonOptions(app, &s->common, "");
  app->callback([run, s] {
    *run = [s] {
      StartCommand("features", s->common);
      if (s->markdown) {
        std::printf("%s", FeatureTablesMarkdown().c_str());
        return;
      }
      PrintTable("dispatcher: UAV row", UavColumns());
      PrintTable("dispatcher: task row", TaskColumns());
      PrintTable("dispatcher: global vector", GlobalColumns());
      PrintTable("velocity controller row", SpeedColumns());
    };
  });
}

}  // namespace tsrl::cli
