// tsrl init-model: a model folder with freshly initialised weights (learn/init_model.h).

#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "core/policy/learned_methods.h"
#include "core/util/strings.h"
#include "learn/init_model.h"
#include "learn/torch_runtime.h"

namespace tsrl::cli {

void AddInitModel(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    InitModelOptions options;
    std::string data_dir;
  };
  auto s = std::make_shared<State>();
  auto* app = root.add_subcommand(
      "init-model", "an untrained model folder (random weights, as training starts them)");
  app->add_option("--method", s->options.method,
                  "a learned method (" + Join(LearnedMethodNames(), ", ") +
                      ") or low (the velocity controller)")
      ->required();
  app->add_option("--data", s->data_dir, "a city folder whose config to start from (optional)");
  app->add_option("--low", s->options.low_dir,
                  "the velocity controller the dispatcher flies, recorded in model.yaml");
  AddCommonOptions(app, &s->common, "output folder (policy.bin, model.yaml or low.yaml)");
  app->callback([run, s] {
    *run = [s] {
      StartCommand("init-model", s->common);
      s->options.config = ResolveConfig(s->common, s->data_dir);
      s->options.out_dir = s->common.out;
      s->options.run = MakeRunInfo("init-model", s->common);
      InitTorchRuntime(s->common.threads);
      std::printf("%s", RunInitModel(s->options).c_str());
    };
  });
}

}  // namespace tsrl::cli
