// Stage I benchmarks (make bench), recorded in build/bench/results.csv as
// - low_forward_us: the learned controller (normalise + actor + mapping) for 30 UAVs, torch-free,
//   one thread;
// - low_forward_torch_us: the same actor forward in libtorch (InferenceMode), for comparison;
// - train_low_transitions_per_s: end-to-end train-low UAV transitions per second (rollout +
//   update);
// - train_high_<method>_decisions_per_s: Stage II training decisions per second (rollouts + PPO
//   updates) of every learned method, and train_high_<method>_update_share, the updates' part;
// - fp32_peak_gflops (one core, measured: flop_floor.h) and, for Stage I and every method,
//   *_update_floor_ratio: the PPO update's seconds over its FLOP floor (its GEMM multiply-adds,
//   counted in a second run of the same training, x 2 / the peak), and *_update_gflops.

#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "bench_results.h"
#include "core/config/config.h"
#include "core/data/preprocess.h"
#include "core/eval/tables.h"
#include "core/infer/dense.h"
#include "core/infer/low_model.h"
#include "core/infer/tsrl_model.h"
#include "core/infer/weights.h"
#include "core/policy/dispatch_step.h"
#include "core/policy/heuristics.h"
#include "core/policy/learned_dispatch.h"
#include "core/policy/learned_methods.h"
#include "core/policy/learned_speed.h"
#include "core/sim/env.h"
#include "core/sim/scenario.h"
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/progress.h"
#include "core/util/strings.h"
#include "core/weather/fetch.h"
#include "flop_floor.h"
#include "learn/dispatch_learner.h"
#include "learn/learners.h"
#include "learn/low_policy.h"
#include "learn/torch_runtime.h"
#include "learn/train_high.h"
#include "learn/train_low.h"
#include "learn/tsrl_net.h"

namespace tsrl {
namespace {

constexpr int kF = SpeedObservation::kFeatures;

LowPolicy& Policy() {
  static LowPolicy policy = [] {
    torch::manual_seed(0);
    return LowPolicy(kF, 256, -1.0);
  }();
  return policy;
}

SpeedObservation Observation(int rows) {
  SpeedObservation obs;
  obs.rows = rows;
  torch::manual_seed(1);
  auto x = torch::randn({rows, kF});
  obs.features.assign(x.data_ptr<float>(), x.data_ptr<float>() + x.numel());
  for (int r = 0; r < rows; ++r) obs.uav.push_back(r);
  return obs;
}

void BM_LowForwardTorchFree30(benchmark::State& state) {
  WeightFile w;
  RunningMeanStd norm(kF);
  ExportLowPolicy(Policy(), norm, &w);
  LearnedSpeedController controller(LowModel::FromWeights(w, {kF, 256, 0.3, 0.7, true}));
  SpeedObservation obs = Observation(30);
  std::vector<double> fraction(30);
  for (auto _ : state) {
    controller.Act(obs, fraction);
    benchmark::DoNotOptimize(fraction.data());
  }
  state.SetLabel(DenseKernelIsa());
}
BENCHMARK(BM_LowForwardTorchFree30)->Unit(benchmark::kMicrosecond)->MinTime(2.0);

void BM_LowForwardTorch30(benchmark::State& state) {
  auto x = torch::randn({30, kF});
  for (auto _ : state) {
    c10::InferenceMode guard;
    auto m = Policy()->Mean(x);
    benchmark::DoNotOptimize(m.data_ptr<float>());
  }
}
BENCHMARK(BM_LowForwardTorch30)->Unit(benchmark::kMicrosecond)->MinTime(2.0);

class Recorder : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      if (r.benchmark_name().find("BM_LowForwardTorchFree30") == 0)
        bench::RecordResult("low_forward_us", r.GetAdjustedRealTime(), "us");
      if (r.benchmark_name().find("BM_LowForwardTorch30") == 0)
        bench::RecordResult("low_forward_torch_us", r.GetAdjustedRealTime(), "us");
    }
  }
};

std::string BenchRunDir(const std::string& name) {
  return (std::filesystem::path(bench::ResultsPath()).parent_path() / name).string();
}

// The rows of a small CSV tsrl wrote (no quoted fields), header included.
std::vector<std::vector<std::string>> CsvRows(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  for (const std::string& line : Split(ReadFile(path), '\n'))
    if (!line.empty()) rows.push_back(Split(line, ','));
  return rows;
}

// The seconds of timing.csv's `phase` and its parts ("update" and "update: forward", ...).
double PhaseSeconds(const std::string& run_dir, const std::string& phase) {
  double seconds = 0;
  for (const auto& row : CsvRows(JoinPath(run_dir, "timing.csv")))
    if (row[0] == phase || row[0].rfind(phase + ": ", 0) == 0) seconds += std::stod(row[1]);
  return seconds;
}

double PeakFlops() {
  static const double peak = [] {
    const double flops = bench::MeasureFp32PeakFlops();
    bench::RecordResult("fp32_peak_gflops", flops / 1e9, "GFLOP/s");
    return flops;
  }();
  return peak;
}

// Runs `train` twice into `out_dir`: timed, then again with the GEMMs counted (which slows it),
// and records NAME_update_floor_ratio and NAME_update_gflops of the timed run's update.
template <typename Train>
void RecordUpdateFloor(const std::string& name, const std::string& out_dir, Train train) {
  std::filesystem::remove_all(out_dir);
  train(out_dir);
  const double update_seconds = PhaseSeconds(out_dir, "update");
  double update_macs = 0;
  {
    const std::string counted_dir = out_dir + "_counted";
    std::filesystem::remove_all(counted_dir);
    bench::GemmPhaseCounter counter;
    train(counted_dir);
    update_macs = counter.Total("update");
  }
  const double floor_seconds = 2 * update_macs / PeakFlops();
  bench::RecordResult(name + "_update_floor_ratio", update_seconds / floor_seconds, "x");
  bench::RecordResult(name + "_update_gflops", 2 * update_macs / update_seconds / 1e9, "GFLOP/s");
}

// Returns the train-low folder, which the Stage II benchmarks fly under.
std::string MeasureTrainLow() {
  Progress::SetQuiet(true);
  TrainLowOptions o;
  o.data_dir = bench::SyntheticCityDir();
  o.config = LoadConfigOver(JoinPath(o.data_dir, "config.yaml"), {},
                            {"low.train.total_steps=150000", "low.train.eval_every=1000000"});
  o.run.command = "train-low";
  RecordUpdateFloor("train_low", BenchRunDir("train_low"), [&](const std::string& dir) {
    o.out_dir = dir;
    RunTrainLow(o);
  });
  o.out_dir = BenchRunDir("train_low");
  // The curve's sps column: transitions per second of rollout + update, per update.
  auto lines = Split(ReadFile(JoinPath(o.out_dir, "curve.csv")), '\n');
  double sum = 0;
  int n = 0;
  for (size_t k = 2; k < lines.size(); ++k) {  // skip the header and the warm-up update
    auto f = Split(lines[k], ',');
    if (f.size() < 11) continue;
    sum += std::stod(f[10]);
    ++n;
  }
  bench::RecordResult("train_low_transitions_per_s", n ? sum / n : 0, "transitions/s");
  return o.out_dir;
}

// Stage II training throughput of every learned method on synthetic Hangzhou, one thread: the
// decisions trained per second of rollouts and PPO updates (timing.csv's collect and update, with
// their parts), in a fixed run of 1024 decisions from a random start (SFG's cloning is a phase of
// its own) with one validation, before training, which is not counted.
void MeasureTrainHigh(const std::string& low_dir) {
  for (const LearnedMethod& method : LearnedMethods()) {
    TrainHighOptions o;
    o.data_dir = bench::SyntheticCityDir();
    o.low_dir = low_dir;
    o.method = method.name;
    std::string name = method.name;
    std::replace(name.begin(), name.end(), '-', '_');
    o.config = LoadConfigOver(
        JoinPath(o.data_dir, "config.yaml"), {},
        {"high.train.total_steps=1024", "high.train.init=random", "high.train.eval_every=1000000",
         "high.train.val_days=1", "high.train.val_seeds=1"});
    o.run.command = "train-high";
    const std::string out_dir = BenchRunDir("train_high_" + name);
    RecordUpdateFloor("train_high_" + name, out_dir, [&](const std::string& dir) {
      o.out_dir = dir;
      RunTrainHigh(o);
    });
    const double collect = PhaseSeconds(out_dir, "collect");
    const double update = PhaseSeconds(out_dir, "update");
    const auto curve = CsvRows(JoinPath(out_dir, "curve.csv"));
    const double decisions = std::stod(curve.back()[0]);  // the step column: decisions so far
    bench::RecordResult("train_high_" + name + "_decisions_per_s", decisions / (collect + update),
                        "decisions/s");
    bench::RecordResult("train_high_" + name + "_update_share", update / (collect + update), "");
  }
}

// Decision latency of every learned method (randomly initialised at its default size): the
// observation builds and decisions of one macro step (several for D2SN, DECO and SMORE, as eval
// measures them), greedy, one thread, over mid-day states of synthetic Hangzhou (every sensing
// task still active), median of 3000 macro steps; each 12th one starts a new episode.
void MeasureDecisions() {
  Config base = LoadConfigOver(JoinPath(bench::SyntheticCityDir(), "config.yaml"), {}, {});
  ScenarioSource source = ScenarioSource::FromCityFolder(base, bench::SyntheticCityDir());
  std::vector<DayScenario> days;
  for (Date d : source.Days(DaySplit::kTrain, 6)) days.push_back(source.Make(d, 1));
  for (const auto& [network, factory] : LearnerFactories()) {
    torch::manual_seed(0);
    std::unique_ptr<DispatchLearner> learner = factory(base);
    RunningMeanStd nu(DispatchObservation::kUavFeatures), nz(DispatchObservation::kTaskFeatures),
        ng(DispatchObservation::kGlobalFeatures);
    WeightFile w;
    learner->ExportWeights(&w);
    ExportNormalizers(nu, nz, ng, &w);
    ModelCard card;
    card.dispatcher = network;
    card.architecture = learner->Architecture();
    std::unique_ptr<DispatchPolicy> policy = FindLearnedMethod(network).load(w, card);
    for (int uavs : {20, 25, 30}) {
      Config config = base;
      config.uav.count = uavs;
      std::vector<SensingEnv> states;
      std::vector<double> airspeed(uavs, KmhToMpm(config.uav.max_speed_kmh));
      for (const auto& day : days) {
        SensingEnv env(config);
        env.Reset(day);
        while (env.now() < 12 * 60) env.MicroStep(airspeed);
        states.push_back(env);
      }
      LearnedDispatcher dispatcher(policy->Clone(), /*sample=*/false);
      DispatchObservation obs;
      std::vector<double> us, per_decision;
      double decisions_sum = 0;
      for (int k = 0; k < 3300; ++k) {
        SensingEnv env = states[k % states.size()];  // a fresh copy: decisions change it
        // A new episode every 12 macro steps, as a role period of DyPS's: its median is an
        // ordinary step, its p99 one that draws roles (from empty trajectories here, so
        // without the LSTM's cost, which eval's decision times include).
        if (k % 12 == 0) dispatcher.Reset(k);
        double spent = 0;
        const int decisions = PlayDispatchStep(env, dispatcher, &obs, &spent);
        benchmark::DoNotOptimize(decisions);
        if (k < 300 || decisions == 0) continue;
        us.push_back(spent);
        per_decision.push_back(spent / decisions);
        decisions_sum += decisions;
      }
      std::string name = network;
      std::replace(name.begin(), name.end(), '-', '_');
      const std::string fleet = std::to_string(uavs);
      bench::RecordResult(name + "_decision_us_" + fleet, Percentile(us, 50), "us");
      bench::RecordResult(name + "_decision_us_" + fleet + "_p99", Percentile(us, 99), "us");
      // These states have every task open and no UAV busy: the worst case for the methods
      // that decide until nothing is feasible, hence also the time per decision.
      bench::RecordResult(name + "_decisions_per_step_" + fleet, decisions_sum / us.size(),
                          "decisions");
      bench::RecordResult(name + "_us_per_decision_" + fleet, Percentile(per_decision, 50), "us");
    }
  }
}

}  // namespace
}  // namespace tsrl

int main(int argc, char** argv) {
  tsrl::InitTorchRuntime(1);
  benchmark::Initialize(&argc, argv);
  tsrl::Recorder recorder;
  benchmark::RunSpecifiedBenchmarks(&recorder);
  tsrl::MeasureDecisions();
  tsrl::MeasureTrainHigh(tsrl::MeasureTrainLow());
  return 0;
}
