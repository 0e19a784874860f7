// tsrl preprocess: LaDe-D orders (or the synthetic city) -> a city folder.

#include <cstdio>
#include <memory>

#include "commands.h"
#include "core/data/preprocess.h"

namespace tsrl::cli {

void AddPreprocess(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    PreprocessOptions options;
  };
  auto s = std::make_shared<State>();
  auto* app =
      root.add_subcommand("preprocess", "LaDe-D orders (or the synthetic city) -> city folder");
  app->add_option("--lade", s->options.lade_path, "LaDe-D delivery CSV (e.g. delivery_hz.csv)");
  app->add_flag("--synthetic", s->options.synthetic,
                "generate the calibrated synthetic city instead");
  AddCommonOptions(app, &s->common, "city folder to write");
  app->callback([run, s] {
    *run = [s] {
      StartCommand("preprocess", s->common);
      s->options.config = ResolveConfig(s->common);
      s->options.out_dir = s->common.out;
      s->options.run = MakeRunInfo("preprocess", s->common);
      PreprocessResult r = RunPreprocess(s->options);
      std::printf("%s", r.table1.c_str());
      std::printf(
          "  rows read %lld, kept %lld, rejected %lld, filtered %lld (see "
          "%s/preprocess_report.csv)\n",
          (long long)r.meta.rows_read, (long long)r.meta.rows_kept, (long long)r.meta.rows_rejected,
          (long long)r.meta.rows_filtered, s->options.out_dir.c_str());
    };
  });
}

}  // namespace tsrl::cli
