#pragma once
// Options every subcommand shares (--config, --set, --threads, --out) and their resolution.

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/config/run_folder.h"

namespace tsrl::cli {

struct CommonOptions {
  std::vector<std::string> configs;
  std::vector<std::string> sets;
  int threads = 1;
  std::string out;
};

// Adds --config, --set, --threads and (when `out_help` is non-empty) --out.
void AddCommonOptions(CLI::App* app, CommonOptions* options, const std::string& out_help);

// Resolves the config. When `city_dir` holds a config.yaml (written by preprocess), it is the
// base, so later commands inherit the city's preset; --config and --set apply on top.
Config ResolveConfig(const CommonOptions& options, const std::string& city_dir = "");

RunInfo MakeRunInfo(const std::string& command, const CommonOptions& options);

// The raw command line, saved by main() for overrides.txt.
void SetArgv(int argc, char** argv);

}  // namespace tsrl::cli
