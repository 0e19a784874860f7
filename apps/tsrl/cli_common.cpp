#include "cli_common.h"

#include "core/util/atomic_file.h"

namespace tsrl::cli {

namespace {
std::vector<std::string> g_argv;
}

void SetArgv(int argc, char** argv) { g_argv.assign(argv, argv + argc); }

void AddCommonOptions(CLI::App* app, CommonOptions* o, const std::string& out_help) {
  app->add_option("--config", o->configs,
                  "YAML config (a file, or an embedded preset: hangzhou, shanghai, paper-literal); "
                  "repeatable, later wins");
  app->add_option("--set", o->sets,
                  "override one key: dotted.key=value (YAML scalar or flow value); "
                  "repeatable, applied after --config");
  app->add_option("--threads", o->threads, "worker threads")->check(CLI::Range(1, 256));
  if (!out_help.empty()) app->add_option("--out", o->out, out_help)->required();
}

Config ResolveConfig(const CommonOptions& o, const std::string& city_dir) {
  if (!city_dir.empty()) {
    std::string base = JoinPath(city_dir, "config.yaml");
    if (FileExists(base)) return LoadConfigOver(base, o.configs, o.sets);
  }
  return LoadConfig(o.configs, o.sets);
}

RunInfo MakeRunInfo(const std::string& command, const CommonOptions& o) {
  RunInfo info;
  info.command = command;
  info.argv = g_argv;
  info.config_files = o.configs;
  info.overrides = o.sets;
  info.threads = o.threads;
  return info;
}

}  // namespace tsrl::cli
