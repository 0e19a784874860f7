// Simulator benchmarks (make bench):
//   sim_uav_steps_per_s  UAV micro-steps per second, one core: 30 UAVs, SFG, max speed, full days
//   obs_build_us         dispatcher observation + masks at 30 UAVs with all 20 tasks active
//   eval_heuristics_s    `eval` of Random, SFG, DFG x 20/25/30 UAVs x 10 test days x 3 seeds
//   fork_copy_us         a planner's fork: a 30-UAV episode's state copied at 12:00
//   rollout_*            Rollout's decisions per second and seconds per episode, its defaults
// on synthetic Hangzhou (built once into build/bench/hangzhou).

#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <memory>

#include "bench_results.h"
#include "core/config/config.h"
#include "core/data/preprocess.h"
#include "core/eval/episode.h"
#include "core/eval/eval.h"
#include "core/policy/heuristics.h"
#include "core/policy/registry.h"
#include "core/sim/scenario.h"
#include "core/util/atomic_file.h"
#include "core/util/progress.h"
#include "core/weather/fetch.h"

namespace tsrl {
namespace {

const ScenarioSource& Source() {
  static ScenarioSource* source = [] {
    return new ScenarioSource(
        ScenarioSource::FromCityFolder(LoadConfig({}, {}), bench::SyntheticCityDir()));
  }();
  return *source;
}

// Never assigns sensing, so that mid-day states still have every task open.
class NullDispatcher : public Dispatcher {
 public:
  MacroAction Decide(const DispatchObservation& obs) override { return NullActionFor(obs); }
};

void BM_FullDaySfg30(benchmark::State& state) {
  Config config = Source().config();
  config.uav.count = 30;
  std::vector<DayScenario> days;
  for (Date d : Source().Days(DaySplit::kTrain, 20)) days.push_back(Source().Make(d, 0));
  SensingEnv env(config);
  SensingFirstGreedy sfg;
  MaxSpeedController max;
  EpisodeRunner runner(&env, &sfg, &max);
  int64_t uav_steps = 0;
  size_t k = 0;
  for (auto _ : state) {
    EpisodeOutcome out = runner.Run(days[k++ % days.size()]);
    benchmark::DoNotOptimize(out.metrics.profit);
    uav_steps += int64_t(env.num_steps()) * env.num_uavs();
  }
  state.counters["uav_steps_per_s"] =
      benchmark::Counter(double(uav_steps), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FullDaySfg30)->Unit(benchmark::kMillisecond)->MinTime(3.0);

// Snapshots at 12:00 of days played without sensing: mixed UAV states, all 20 tasks active.
std::vector<std::unique_ptr<SensingEnv>> NoonSnapshots(const Config& config,
                                                       const std::vector<DayScenario>& days) {
  std::vector<std::unique_ptr<SensingEnv>> snapshots;
  std::vector<double> airspeed(config.uav.count, KmhToMpm(config.uav.max_speed_kmh));
  for (const auto& day : days) {
    auto env = std::make_unique<SensingEnv>(config);
    env->Reset(day);
    while (env->now() < 12 * 60) env->MicroStep(airspeed);
    snapshots.push_back(std::move(env));
  }
  return snapshots;
}

void BM_ObsBuild30x20(benchmark::State& state) {
  Config config = Source().config();
  config.uav.count = 30;
  std::vector<DayScenario> days;
  for (Date d : Source().Days(DaySplit::kTrain, 8)) days.push_back(Source().Make(d, 1));
  // Snapshots at 12:00 of days played without sensing: mixed UAV states, all 20 tasks active.
  std::vector<std::unique_ptr<SensingEnv>> snapshots = NoonSnapshots(config, days);
  DispatchObservation obs;
  int active = 0;
  snapshots[0]->BuildDispatchObservation(&obs);
  for (auto m : obs.task_mask) active += m;
  size_t k = 0;
  for (auto _ : state) {
    snapshots[k++ % snapshots.size()]->BuildDispatchObservation(&obs);
    benchmark::DoNotOptimize(obs.any_valid);
  }
  state.counters["active_tasks"] = active;
}
BENCHMARK(BM_ObsBuild30x20)->Unit(benchmark::kMicrosecond)->MinTime(2.0);

// A planner's fork: the state of a 30-UAV episode at 12:00 copied into a scratch environment
// (the episode's own day, so only the copy is timed).
void BM_ForkCopy30(benchmark::State& state) {
  Config config = Source().config();
  config.uav.count = 30;
  std::vector<DayScenario> days;
  for (Date d : Source().Days(DaySplit::kTrain, 8)) days.push_back(Source().Make(d, 1));
  std::vector<std::unique_ptr<SensingEnv>> snapshots = NoonSnapshots(config, days);
  SensingEnv fork(config);
  size_t k = 0;
  for (auto _ : state) {
    const size_t i = k++ % snapshots.size();
    fork.CopyStateFrom(*snapshots[i], days[i]);
    benchmark::DoNotOptimize(fork.profit());
  }
}
BENCHMARK(BM_ForkCopy30)->Unit(benchmark::kMicrosecond)->MinTime(2.0);

class Recorder : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      if (r.benchmark_name().find("BM_FullDaySfg30") == 0)
        bench::RecordResult("sim_uav_steps_per_s", r.counters.at("uav_steps_per_s").value,
                            "steps/s");
      if (r.benchmark_name().find("BM_ObsBuild30x20") == 0)
        bench::RecordResult("obs_build_us", r.GetAdjustedRealTime(), "us");
      if (r.benchmark_name().find("BM_ForkCopy30") == 0)
        bench::RecordResult("fork_copy_us", r.GetAdjustedRealTime(), "us");
    }
  }
};

void MeasureEval() {
  Progress::SetQuiet(true);
  EvalOptions o;
  o.data_dir = bench::SyntheticCityDir();
  o.baselines = {"Random", "SFG", "DFG"};
  o.uavs = {20, 25, 30};
  o.seeds = {0, 1, 2};
  o.out_dir = JoinPath(std::filesystem::path(bench::ResultsPath()).parent_path().string(),
                       "eval_heuristics");
  o.threads = 1;
  o.config = LoadConfigOver(JoinPath(o.data_dir, "config.yaml"), {}, {});
  o.run.command = "eval";
  EvalResult r = RunEval(o);
  std::printf("eval: %zu episodes, one worker\n%s", r.results.size(), r.table.c_str());
  bench::RecordResult("eval_heuristics_s", r.seconds, "s");
}

// Rollout at its defaults (docs/methods.md §17) on one core: decisions per second and seconds
// per episode over test days at 20, 25 and 30 UAVs, SFG's base at v_max.
void MeasureRollout() {
  for (int uavs : {20, 25, 30}) {
    Config config = Source().config();
    config.uav.count = uavs;
    ComponentContext context;
    context.config = &config;
    auto rollout = MakeDispatcher("rollout", context);
    MaxSpeedController max;
    SensingEnv env(config);
    EpisodeRunner runner(&env, rollout.get(), &max);
    runner.EnablePlanning({&Source(), [] { return std::make_unique<MaxSpeedController>(); }});
    const std::vector<Date> days = Source().Days(DaySplit::kTest, 3);
    size_t decisions = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (Date d : days) decisions += runner.Run(Source().Make(d, 0)).decision_us.size();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string u = std::to_string(uavs);
    std::printf("rollout: %d UAVs, %zu decisions in %.2f s (%zu episodes)\n", uavs, decisions,
                seconds, days.size());
    bench::RecordResult("rollout_decisions_per_s_u" + u, double(decisions) / seconds, "1/s");
    bench::RecordResult("rollout_episode_s_u" + u, seconds / double(days.size()), "s");
  }
}

}  // namespace
}  // namespace tsrl

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  tsrl::Recorder recorder;
  benchmark::RunSpecifiedBenchmarks(&recorder);
  tsrl::MeasureEval();
  tsrl::MeasureRollout();
  return 0;
}
