#include "cli_common.h"

#include <algorithm>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/log.h"
#include "core/util/progress.h"
#include "core/util/strings.h"

namespace tsrl::cli {

namespace {
std::vector<std::string> g_argv;
}

void SetArgv(int argc, char** argv) { g_argv.assign(argv, argv + argc); }
const std::vector<std::string>& Argv() { return g_argv; }

void AddCommonOptions(CLI::App* app, CommonOptions* o, const std::string& out_help) {
  app->add_option("--config", o->configs,
                  "YAML config (a file, or an embedded preset: hangzhou, shanghai, paper-literal, "
                  "hangzhou_contended); "
                  "repeatable, later wins");
  app->add_option("--set", o->sets,
                  "override one key: dotted.key=value (YAML scalar or flow value); "
                  "repeatable, applied after --config");
  app->add_option("--threads", o->threads, "worker threads (1-256)");
  app->add_option("--log-level", o->log_level,
                  "stderr detail: trace, debug, info (default), warn, error, off; the run "
                  "folder's log.txt always holds debug");
  app->add_flag("-v,--verbose", o->verbose, "same as --log-level debug");
  app->add_flag("-q,--quiet", o->quiet, "same as --log-level warn, and no progress lines");
  if (!out_help.empty()) app->add_option("--out", o->out, out_help)->required();
}

void StartCommand(const std::string& command, const CommonOptions& o) {
  log::SetCommand(command);
  log::Level level = log::Level::kInfo;
  if (o.verbose) level = log::Level::kDebug;
  if (o.quiet) level = log::Level::kWarn;
  if (!o.log_level.empty()) level = log::ParseLevel(o.log_level);
  log::SetConsoleLevel(level);
  if (level > log::Level::kInfo) Progress::SetQuiet(true);
  if (o.threads < 1 || o.threads > 256)
    throw UsageError("--threads: expected an integer in [1, 256], got " +
                     std::to_string(o.threads));
}

Config ResolveConfig(const CommonOptions& o, const std::string& city_dir, CityFolder city) {
  if (!city_dir.empty()) {
    std::string base = JoinPath(city_dir, "config.yaml");
    if (FileExists(base)) return LoadConfigOver(base, o.configs, o.sets);
    if (city == CityFolder::kRequired)
      throw UsageError("--data '" + city_dir + "' is not a city folder (no config.yaml); make " +
                       "one with tsrl preprocess");
  }
  return LoadConfig(o.configs, o.sets);
}

std::vector<int64_t> Deduplicated(std::vector<int64_t> values, const std::string& option) {
  std::vector<int64_t> once;
  for (int64_t v : values)
    if (std::find(once.begin(), once.end(), v) == once.end()) once.push_back(v);
  if (once.size() < values.size())
    log::Warn(
        "{} lists a value twice: each is used once (a repeated fleet size or seed would "
        "count its episodes twice)",
        option);
  return once;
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

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  for (const auto& part : Split(text, ','))
    if (!Trim(part).empty()) out.emplace_back(Trim(part));
  return out;
}

std::vector<int64_t> IntListAs(const std::string& text, const std::string& option,
                               const std::string& key) {
  std::vector<int64_t> out;
  for (const auto& part : SplitList(text)) out.push_back(ParseIntegerAs(key, part, option));
  return Deduplicated(std::move(out), option);
}

}  // namespace tsrl::cli
