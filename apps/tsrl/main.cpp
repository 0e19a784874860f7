// tsrl: the command-line entry point. Only CLI wiring lives here; every subcommand is a
// RunXxx(options) in lib/ that tests and sweeps call directly.

#include <malloc.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>

#include "cli_common.h"
#include "core/data/preprocess.h"
#include "core/eval/eval.h"
#include "core/util/build_info.h"
#include "core/util/error.h"
#include "core/util/strings.h"
#include "core/weather/fetch.h"
#ifdef TSRL_WITH_TORCH
#include "learn/torch_runtime.h"
#include "learn/train_high.h"
#include "learn/train_low.h"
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

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  for (const auto& part : Split(text, ','))
    if (!Trim(part).empty()) out.emplace_back(Trim(part));
  return out;
}

template <class T>
std::vector<T> NumberList(const std::string& text, const char* option) {
  std::vector<T> out;
  for (const auto& part : SplitList(text)) {
    auto v = ParseInt(part);
    if (!v || *v < 0)
      throw UsageError(std::string(option) + ": '" + part + "' is not a non-negative integer");
    out.push_back(static_cast<T>(*v));
  }
  return out;
}

void AddEval(CLI::App& root, std::function<void()>* run) {
  auto* app =
      root.add_subcommand("eval", "evaluate methods on a city folder -> results.csv, summary.csv");
  static CommonOptions common;
  static EvalOptions options;
  static std::string baselines, uavs, seeds = "0", split = "test", speeds;
  app->add_option("--data", options.data_dir, "city folder")->required();
  app->add_option("--model", options.model_dir,
                  "trained dispatcher folder (its method comes from model.yaml)");
  app->add_option("--baseline", baselines,
                  "methods, comma-separated (case-insensitive): Random,SFG,DFG,...");
  app->add_option("--low", options.low_dir,
                  "trained velocity controller folder, for methods flying `learned`");
  app->add_option(
      "--speed", speeds,
      "fly every method with these speed controllers instead of its own, comma-separated "
      "(max, learned, fixed)");
  app->add_option("--uavs", uavs, "fleet sizes, e.g. 20,25,30 (default uav.count)");
  app->add_option("--split", split, "days to evaluate: test, val or train");
  app->add_option("--days", options.days, "only the first N days of the split")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--seeds", seeds, "episode seeds, e.g. 0,1,2 (sensing tasks and random choices)");
  app->add_option("--trace", options.trace_dir,
                  "also write steps.csv and events.csv per method and fleet size");
  app->add_flag("--sample", options.sample,
                "learned dispatchers sample instead of taking the argmax");
  AddCommonOptions(app, &common, "output folder");
  app->callback([run] {
    *run = [] {
      options.config = ResolveConfig(common, options.data_dir);
      options.baselines = SplitList(baselines);
      options.speeds = SplitList(speeds);
      options.uavs = NumberList<int>(uavs, "--uavs");
      options.seeds = NumberList<uint64_t>(seeds, "--seeds");
      options.split = ParseSplit(split);
      options.out_dir = common.out;
      options.threads = common.threads;
      options.run = MakeRunInfo("eval", common);
      EvalResult r = RunEval(options);
      std::printf("%s", r.table.c_str());
      std::printf("%zu episodes in %.1f s -> %s/results.csv, summary.csv\n", r.results.size(),
                  r.seconds, options.out_dir.c_str());
    };
  });
}

#ifdef TSRL_WITH_TORCH
// --steps, --seed and --resume of a training stage; `stage` is "low" or "high".
struct TrainingFlags {
  int64_t steps = 0, seed = -1;
  void Add(CLI::App* app, const std::string& stage, const char* what, bool* resume) {
    app->add_option("--steps", steps,
                    std::string(what) + " to train on (" + stage + ".train.total_steps)")
        ->check(CLI::PositiveNumber);
    app->add_option("--seed", seed, "training seed (" + stage + ".train.seed)")
        ->check(CLI::NonNegativeNumber);
    app->add_flag("--resume", *resume, "continue the checkpoint in --out");
  }
  // The flags as --set overrides, after the user's own.
  CommonOptions Resolve(const CommonOptions& common, const std::string& stage) const {
    CommonOptions resolved = common;
    if (steps > 0) resolved.sets.push_back(stage + ".train.total_steps=" + std::to_string(steps));
    if (seed >= 0) resolved.sets.push_back(stage + ".train.seed=" + std::to_string(seed));
    return resolved;
  }
};

void AddTrainLow(CLI::App& root, std::function<void()>* run) {
  auto* app =
      root.add_subcommand("train-low", "Stage I: train the wind-aware velocity controller (PPO)");
  static CommonOptions common;
  static TrainLowOptions options;
  static TrainingFlags flags;
  app->add_option("--data", options.data_dir, "city folder")->required();
  flags.Add(app, "low", "UAV transitions", &options.resume);
  AddCommonOptions(app, &common, "output folder (policy.bin, low.yaml, curve.csv, checkpoint.pt)");
  app->callback([run] {
    *run = [] {
      CommonOptions resolved = flags.Resolve(common, "low");
      options.config = ResolveConfig(resolved, options.data_dir);
      options.out_dir = common.out;
      options.run = MakeRunInfo("train-low", resolved);
      InitTorchRuntime(common.threads);
      std::printf("%s", RunTrainLow(options).summary.c_str());
    };
  });
}

void AddTrainHigh(CLI::App& root, std::function<void()>* run) {
  auto* app = root.add_subcommand(
      "train-high", "Stage II: train the sensing dispatcher (PPO) over a frozen Stage I");
  static CommonOptions common;
  static TrainHighOptions options;
  static TrainingFlags flags;
  app->add_option("--data", options.data_dir, "city folder")->required();
  app->add_option("--low", options.low_dir, "the frozen velocity controller (a train-low folder)")
      ->required();
  app->add_option("--variant", options.variant,
                  "tsrl (default), wo-sd (single-stage) or wo-sr (no shaping)");
  flags.Add(app, "high", "dispatcher decisions", &options.resume);
  AddCommonOptions(app, &common,
                   "output folder (policy.bin, model.yaml, curve.csv, checkpoint.pt)");
  app->callback([run] {
    *run = [] {
      CommonOptions resolved = flags.Resolve(common, "high");
      options.config = ResolveConfig(resolved, options.data_dir);
      options.out_dir = common.out;
      options.run = MakeRunInfo("train-high", resolved);
      InitTorchRuntime(common.threads);
      std::printf("%s", RunTrainHigh(options).summary.c_str());
    };
  });
}
#endif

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
  tsrl::cli::AddEval(app, &run);
#ifdef TSRL_WITH_TORCH
  tsrl::cli::AddTrainLow(app, &run);
  tsrl::cli::AddTrainHigh(app, &run);
#endif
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
