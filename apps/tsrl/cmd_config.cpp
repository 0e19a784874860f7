// tsrl config: the fully resolved config as YAML.

#include <cstdio>
#include <memory>

#include "commands.h"

namespace tsrl::cli {

void AddConfig(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    std::string data;
  };
  auto s = std::make_shared<State>();
  auto* app = root.add_subcommand("config", "print the fully resolved config");
  app->add_option("--data", s->data, "city folder whose config.yaml is the base");
  AddCommonOptions(app, &s->common, "");
  app->callback([run, s] {
    *run = [s] {
      StartCommand("config", s->common);
      std::printf("%s", ConfigToYaml(ResolveConfig(s->common, s->data)).c_str());
    };
  });
}

}  // namespace tsrl::cli
