// tsrl: the command-line entry point. Only the list of subcommands lives here; each is one
// cmd_<name>.cpp (commands.h) over a RunXxx(options) in lib/ that tests and sweeps call too.

#include <malloc.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "commands.h"
#include "core/util/build_info.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/strings.h"
#ifdef TSRL_WITH_TORCH
#include "learn/torch_runtime.h"
#endif

namespace {

using AddFn = void (*)(CLI::App&, tsrl::cli::RunFn*);

constexpr AddFn kCommands[] = {
    tsrl::cli::AddPreprocess, tsrl::cli::AddFetchWeather, tsrl::cli::AddEval,
    tsrl::cli::AddTuneSpeed,
#ifdef TSRL_WITH_TORCH
    tsrl::cli::AddTrainLow,   tsrl::cli::AddTrainHigh,    tsrl::cli::AddInitModel,
#endif
    tsrl::cli::AddSweep,      tsrl::cli::AddAblate,       tsrl::cli::AddConfig,
    tsrl::cli::AddFeatures,   tsrl::cli::AddReplay,
};

// CLI11 reports an unknown first word as a missing subcommand; name it instead.
bool RejectUnknownSubcommand(const CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return false;
  std::vector<std::string> names;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    if (sub->get_name() == argv[1]) return false;
    names.push_back(sub->get_name());
  }
  std::fprintf(stderr, "tsrl: error: unknown subcommand '%s' (available: %s; tsrl --help)\n",
               argv[1], tsrl::Join(names, ", ").c_str());
  return true;
}

int Fail(int code, const std::string& message) {
  tsrl::log::Error("{}", message);
  tsrl::log::CloseFiles();
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  // Keep freed tensor-sized buffers in the process instead of returning them to the kernel and
  // faulting them in again every step (docs/running.md §7).
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  tsrl::cli::SetArgv(argc, argv);
  tsrl::InstallInterruptHandlers();
#ifdef TSRL_WITH_TORCH
  tsrl::InitTorchRuntime(1);
#endif

  CLI::App app{"tsrl: two-timescale RL for delivery-drone participatory sensing"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("tsrl ") + tsrl::TsrlVersion());
  tsrl::cli::RunFn run;
  for (AddFn add : kCommands) add(app, &run);
  if (RejectUnknownSubcommand(app, argc, argv)) return 2;
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  try {
    run();
    tsrl::log::CloseFiles();
    return 0;
  } catch (const tsrl::Interrupted& e) {
    return Fail(e.exit_code(), std::string(e.what()) + "; " + tsrl::InterruptAdvice());
  } catch (const tsrl::UsageError& e) {
    return Fail(2, e.what());
  } catch (const std::exception& e) {
    return Fail(1, e.what());
  }
}
