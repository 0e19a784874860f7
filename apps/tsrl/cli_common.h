#pragma once
// What every subcommand shares: --config, --set, --threads, --out and the logging flags, their
// resolution into a Config and a RunInfo, and the checked parsing of numeric lists.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/config/run_folder.h"

namespace tsrl::cli {

// What main() runs once the command line is parsed.
using RunFn = std::function<void()>;

struct CommonOptions {
  std::vector<std::string> configs;
  std::vector<std::string> sets;
  int threads = 1;
  std::string out;
  std::string log_level;
  bool verbose = false, quiet = false;
};

// Adds --config, --set, --threads, --log-level, -v, -q and (when `out_help` is non-empty) --out.
void AddCommonOptions(CLI::App* app, CommonOptions* options, const std::string& out_help);

// Applies the logging flags and names the subcommand on stderr lines. Call first in a run.
void StartCommand(const std::string& command, const CommonOptions& options);

// Whether a folder given as a city must be one (--data), or may be new (fetch-weather --out).
enum class CityFolder { kRequired, kOptional };

// Resolves the config. When `city_dir` holds a config.yaml (written by preprocess), it is the
// base, so later commands inherit the city's preset; --config and --set apply on top. A
// `city_dir` without one is refused (UsageError) unless `city` is kOptional.
Config ResolveConfig(const CommonOptions& options, const std::string& city_dir = "",
                     CityFolder city = CityFolder::kRequired);

RunInfo MakeRunInfo(const std::string& command, const CommonOptions& options);

// "20,25,30" -> integers, each checked as config key `key` is checked in a file (so --uavs takes
// exactly what uav.count takes); an empty text gives an empty list.
std::vector<int64_t> IntListAs(const std::string& text, const std::string& option,
                               const std::string& key);
std::vector<std::string> SplitList(const std::string& text);

// The raw command line, saved by main() for overrides.txt.
void SetArgv(int argc, char** argv);
const std::vector<std::string>& Argv();

}  // namespace tsrl::cli
