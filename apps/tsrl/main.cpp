// tsrl: the command-line entry point. Only CLI wiring lives here; every subcommand is a
// RunXxx(options) in lib/ that tests and sweeps call directly.

#include <malloc.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>

#include "cli_common.h"
#include "core/data/preprocess.h"
#include "core/util/build_info.h"
#include "core/util/error.h"
#include "core/weather/fetch.h"
#ifdef TSRL_WITH_TORCH
#include "learn/torch_runtime.h"
#endif

namespace tsrl::cli {
namespace {

void AddPreprocess(CLI::App& root, std::function<void()>* run) {
  auto* app =
      root.add_subcommand("preprocess", "LaDe-D orders (or the synthetic city) -> city folder");
  static CommonOptions common;
  static PreprocessOptions options;
  app->add_option("--lade", options.lade_path, "LaDe-D delivery CSV (e.g. delivery_hz.csv)");
  app->add_flag("--synthetic", options.synthetic, "generate the calibrated synthetic city instead");
  AddCommonOptions(app, &common, "city folder to write");
  app->callback([run] {
    *run = [] {
      options.config = ResolveConfig(common);
      options.out_dir = common.out;
      options.run = MakeRunInfo("preprocess", common);
      PreprocessResult r = RunPreprocess(options);
      std::printf("%s", r.table1.c_str());
      std::printf(
          "  rows read %lld, kept %lld, rejected %lld, filtered %lld (see "
          "%s/preprocess_report.csv)\n",
          (long long)r.meta.rows_read, (long long)r.meta.rows_kept, (long long)r.meta.rows_rejected,
          (long long)r.meta.rows_filtered, options.out_dir.c_str());
    };
  });
}

void AddFetchWeather(CLI::App& root, std::function<void()>* run) {
  auto* app =
      root.add_subcommand("fetch-weather", "hourly 100 m wind -> weather.csv in the city folder");
  static CommonOptions common;
  static FetchWeatherOptions options;
  static std::string base_url;
  app->add_option("--base-url", base_url, "Open-Meteo archive base URL (default weather.base_url)");
  app->add_option("--from-file", options.from_file, "a downloaded Open-Meteo JSON or CSV");
  app->add_flag("--synthetic", options.synthetic, "write the seeded synthetic series");
  app->add_flag("--refresh", options.refresh, "ignore the cached raw response");
  AddCommonOptions(app, &common, "city folder");
  app->callback([run] {
    *run = [] {
      CommonOptions resolved = common;
      if (!base_url.empty()) resolved.sets.push_back("weather.base_url=" + base_url);
      options.config = ResolveConfig(resolved, common.out);
      options.out_dir = common.out;
      options.run = MakeRunInfo("fetch-weather", resolved);
      FetchWeatherResult r = RunFetchWeather(options);
      std::printf("weather: %d hours (%d filled) from %s%s, mean wind %.2f m/s -> %s/weather.csv\n",
                  r.hours, r.filled, r.source.c_str(), r.from_cache ? " (cached)" : "",
                  r.mean_speed_ms, options.out_dir.c_str());
    };
  });
}

void AddConfig(CLI::App& root, std::function<void()>* run) {
  auto* app = root.add_subcommand("config", "print the fully resolved config");
  static CommonOptions common;
  static std::string data;
  app->add_option("--data", data, "city folder whose config.yaml is the base");
  AddCommonOptions(app, &common, "");
  app->callback([run] {
    *run = [] { std::printf("%s", ConfigToYaml(ResolveConfig(common, data)).c_str()); };
  });
}

}  // namespace
}  // namespace tsrl::cli

int main(int argc, char** argv) {
  // Keep freed tensor-sized buffers in the process instead of returning them to the kernel and
  // faulting them in again every step (ENGINEERING.md 2).
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  tsrl::cli::SetArgv(argc, argv);
#ifdef TSRL_WITH_TORCH
  tsrl::InitTorchRuntime(1);
#endif

  CLI::App app{"tsrl: two-timescale RL for delivery-drone participatory sensing"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("tsrl ") + tsrl::TsrlVersion());
  std::function<void()> run;
  tsrl::cli::AddPreprocess(app, &run);
  tsrl::cli::AddFetchWeather(app, &run);
  tsrl::cli::AddConfig(app, &run);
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
    return 0;
  } catch (const tsrl::UsageError& e) {
    std::fprintf(stderr, "tsrl: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tsrl: error: %s\n", e.what());
    return 1;
  }
}
