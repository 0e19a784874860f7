#pragma once
// One function per subcommand, each in its own cmd_<name>.cpp (LLVM's tools): it declares the
// subcommand's options on `root` and, when the subcommand is chosen, sets `run` to the work,
// which calls the library's RunXxx(options). main.cpp is only the list.

#include <CLI/CLI.hpp>

#include "cli_common.h"

namespace tsrl::cli {

void AddPreprocess(CLI::App& root, RunFn* run);
void AddFetchWeather(CLI::App& root, RunFn* run);
void AddEval(CLI::App& root, RunFn* run);
void AddTuneSpeed(CLI::App& root, RunFn* run);
void AddTrainLow(CLI::App& root, RunFn* run);   // needs libtorch
void AddTrainHigh(CLI::App& root, RunFn* run);  // needs libtorch
void AddInitModel(CLI::App& root, RunFn* run);  // needs libtorch
void AddSweep(CLI::App& root, RunFn* run);
void AddAblate(CLI::App& root, RunFn* run);
void AddConfig(CLI::App& root, RunFn* run);
void AddFeatures(CLI::App& root, RunFn* run);
void AddReplay(CLI::App& root, RunFn* run);

}  // namespace tsrl::cli
