#include "core/eval/eval.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "core/eval/episode.h"
#include "core/eval/trace.h"
#include "core/infer/low_model.h"
#include "core/policy/learned_methods.h"
#include "core/policy/model_card.h"
#include "core/policy/model_store.h"
#include "core/policy/registry.h"
#include "core/sim/scenario.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/fault.h"
#include "core/util/folder_lock.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/progress.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

struct MethodRun {
  std::string name;
  std::string dispatcher, speed;
  bool baseline = true;
  ComponentContext context;
};

struct Job {
  size_t method;
  int uavs;
  Date date;
  uint64_t seed;
};

std::string FolderName(const std::string& method) {
  std::string out;
  for (char c : method)
    out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '-';
  return out;
}

// The trained folder of a learned method named in --baseline that no --model gave:
// <models_dir>/<train-high --method>, whose model.yaml must name the method.
std::string FindTrainedModel(const MethodSpec& spec, const std::string& models_dir,
                             const std::string& data_dir, std::string* low_dir) {
  const std::string how = "train it with `tsrl train-high --method " + spec.train_method +
                          " --data " + data_dir + " --low LOW --out " +
                          (models_dir.empty() ? std::string("runs") : models_dir) + "/" +
                          spec.train_method + "`";
  if (models_dir.empty())
    throw UsageError("method " + spec.name + " needs a trained dispatcher: give --model DIR or " +
                     "--models DIR, or " + how);
  const std::string dir = JoinPath(models_dir, spec.train_method);
  if (!FileExists(JoinPath(dir, "model.yaml")))
    throw UsageError("method " + spec.name + " needs a trained dispatcher: looked in " + dir +
                     " (no model.yaml); " + how);
  ModelCard card = ReadCheckedModelCard(dir);
  if (ToLower(card.method) != ToLower(spec.model))
    throw UsageError("method " + spec.name + ": " + dir + "/model.yaml is a " + card.method +
                     " model, not " + spec.model + "; " + how);
  *low_dir = card.low_dir;
  return dir;
}

// The methods of an eval, in command-line order, then the --model folders no --baseline name
// took. A learned method named in --baseline flies the --model folder whose model.yaml names it,
// else <--models>/<its train-high --method>.
std::vector<MethodRun> MethodsToRun(const EvalOptions& opt) {
  struct TrainedFolder {
    std::string dir;
    ModelCard card;
    bool taken = false;  // evaluated under a --baseline name already
  };
  std::vector<TrainedFolder> folders;
  std::set<std::string> seen_dirs;
  for (const auto& dir : opt.model_dirs) {
    if (!seen_dirs.insert(std::filesystem::weakly_canonical(dir).string()).second) {
      log::Warn("--model {} is given twice: evaluated once", dir);
      continue;
    }
    folders.push_back({dir, ReadCheckedModelCard(dir)});
  }
  auto make_run = [&](const std::string& name, const std::string& dispatcher,
                      const std::string& speed, bool baseline, const std::string& model_dir,
                      const std::string& trained_low_dir) {
    MethodRun m{name, dispatcher, speed, baseline, {}};
    m.context.model_dir = model_dir;
    m.context.low_dir = opt.low_dir.empty() ? trained_low_dir : opt.low_dir;
    m.context.tuned_dir = opt.tuned_dir;
    m.context.sample = opt.sample;
    return m;
  };
  std::vector<MethodRun> methods;
  std::set<std::string> named;  // one run per method, however it is spelled
  for (const auto& name : opt.baselines) {
    const MethodSpec& spec = FindMethod(name);
    if (!named.insert(spec.name).second) {
      log::Warn("--baseline names {} twice ({}): evaluated once", spec.name, name);
      continue;
    }
    std::string dir, low_dir;
    for (auto& f : folders) {
      if (!spec.learned() || !dir.empty() || ToLower(f.card.method) != ToLower(spec.model))
        continue;
      dir = f.dir;
      low_dir = f.card.low_dir;
      f.taken = f.taken || spec.name == f.card.method;
    }
    if (spec.learned() && dir.empty())
      dir = FindTrainedModel(spec, opt.models_dir, opt.data_dir, &low_dir);
    methods.push_back(
        make_run(spec.name, spec.dispatcher, spec.speed, spec.baseline, dir, low_dir));
  }
  for (const auto& f : folders)
    if (!f.taken) {
      if (!named.insert(f.card.method).second)
        throw UsageError("--model " + f.dir + " is a second " + f.card.method +
                         " folder: one run per method (evaluate each folder on its own)");
      methods.push_back(make_run(f.card.method, f.card.dispatcher, f.card.speed, f.card.baseline,
                                 f.dir, f.card.low_dir));
    }
  return methods;
}

}  // namespace

EvalResult RunEval(const EvalOptions& opt) {
  auto t_start = std::chrono::steady_clock::now();
  if (opt.data_dir.empty()) throw UsageError("eval needs --data DIR (a city folder)");
  if (opt.out_dir.empty()) throw UsageError("eval needs --out DIR");
  if (opt.baselines.empty() && opt.model_dirs.empty())
    throw UsageError("eval needs --baseline NAMES and/or --model DIR");
  for (const auto& speed : opt.speeds) {
    auto names = SpeedControllerNames();
    if (std::find(names.begin(), names.end(), speed) == names.end())
      throw UsageError("--speed '" + speed + "' is not a registered speed controller (" +
                       Join(names, ", ") + ")");
  }
  const Config& base = opt.config;

  std::vector<MethodRun> methods = MethodsToRun(opt);
  if (!opt.speeds.empty()) {
    std::vector<MethodRun> flown;
    for (const auto& m : methods)
      for (const auto& speed : opt.speeds) {
        MethodRun r = m;
        if (speed != m.speed) {
          r.speed = speed;
          r.name += "+" + speed;  // e.g. SFG+learned: keeps tables from different speeds apart
        }
        if (std::none_of(flown.begin(), flown.end(),
                         [&](const MethodRun& f) { return f.name == r.name; }))
          flown.push_back(r);
      }
    methods = flown;
  }
  for (const auto& m : methods) {
    if (m.speed == "learned" && m.context.low_dir.empty())
      throw UsageError("method " + m.name +
                       " flies the learned velocity controller: give --low DIR");
    if (m.speed == "learned") RequireCompleteRun(m.context.low_dir, "--low", opt.allow_incomplete);
    if (m.speed == "tuned" && m.context.tuned_dir.empty())
      throw UsageError("method " + m.name +
                       " flies the tuned constant speed: give --tuned DIR (from tsrl tune-speed)");
  }
  std::set<std::string> warned;  // each folder's city is checked once
  for (const auto& m : methods) {
    if (!m.context.model_dir.empty()) {
      RequireCompleteRun(m.context.model_dir, "--model", opt.allow_incomplete);
      if (warned.insert(m.context.model_dir).second)
        WarnIfOtherCity(ReadModelCard(m.context.model_dir).city, base.city.name,
                        m.name + " (" + m.context.model_dir + ")");
    }
    if (m.speed == "learned" && warned.insert(m.context.low_dir).second)
      WarnIfOtherCity(ReadLowModelCard(m.context.low_dir).city, base.city.name,
                      "the velocity controller " + m.context.low_dir);
  }
  ModelStore models;
  for (auto& m : methods) {
    m.context.models = &models;
    try {  // a method that cannot be built fails now, not after the others' episodes
      (void)MakeDispatcher(m.dispatcher, m.context);
    } catch (const UsageError& e) {
      throw UsageError("method " + m.name + ": " + e.what());
    }
  }

  ScenarioSource source = ScenarioSource::FromCityFolder(base, opt.data_dir);
  std::vector<Date> days = source.Days(opt.split, opt.days);
  if (days.empty()) throw UsageError(opt.data_dir + " has no " + SplitName(opt.split) + " days");
  std::vector<int> fleets = opt.uavs.empty() ? std::vector<int>{base.uav.count} : opt.uavs;
  std::vector<uint64_t> seeds = opt.seeds.empty() ? std::vector<uint64_t>{0} : opt.seeds;

  RunInfo run = opt.run;
  run.threads = opt.threads;
  std::vector<std::string> seed_text;
  for (auto s : seeds) seed_text.push_back(std::to_string(s));
  run.seeds["episode_seeds"] = "[" + Join(seed_text, ", ") + "]";
  if (!opt.trace_dir.empty()) RequireTraceFolder(opt.trace_dir);
  RunFolder folder(opt.out_dir, base, run, RunFolderOptions::Staged());

  std::vector<Job> jobs;
  for (size_t m = 0; m < methods.size(); ++m)
    for (int n : fleets)
      for (Date d : days)
        for (uint64_t s : seeds) jobs.push_back({m, n, d, s});

  std::vector<ResultRow> rows(jobs.size());
  std::atomic<size_t> next{0};
  std::mutex error_mutex;
  std::string first_error;
  bool usage_error = false;
  Progress progress("eval", static_cast<int64_t>(jobs.size()), "episodes");
  const City& city = source.city();
  std::unique_ptr<TraceWriter> traces;
  FolderLock trace_lock;
  if (!opt.trace_dir.empty()) {
    trace_lock = FolderLock(opt.trace_dir, "eval --trace");
    std::vector<std::string> folder_of_job;
    for (const Job& job : jobs)
      folder_of_job.push_back(FolderName(methods[job.method].name) + "_u" +
                              std::to_string(job.uavs));
    traces = std::make_unique<TraceWriter>(opt.trace_dir, std::move(folder_of_job));
  }
  // Fault injection for the tests of the signal path: an interrupt after N episodes, or every
  // episode made to last N ms longer so there is time to send a real signal.
  const auto interrupt_after = InjectedFault("interrupt-after-episodes");
  const auto stall = InjectedFault("stall-episodes");
  std::atomic<int> finished{0};

  auto worker = [&] {
    while (true) {
      size_t k = next++;
      if (k >= jobs.size()) return;
      const Job& job = jobs[k];
      const MethodRun& method = methods[job.method];
      try {
        CheckInterrupt();
        Config config = base;
        config.uav.count = job.uavs;
        ComponentContext context = method.context;
        context.config = &config;
        auto dispatcher = MakeDispatcher(method.dispatcher, context);
        auto speed = MakeSpeedController(method.speed, context);
        SensingEnv env(config);
        EpisodeRunner runner(&env, dispatcher.get(), speed.get());
        DayScenario day = source.Make(job.date, job.seed);
        std::unique_ptr<TraceRecorder> trace;
        if (traces) trace = std::make_unique<TraceRecorder>(day);
        EpisodeOutcome outcome = runner.Run(day, trace.get());
        if (trace) traces->Add(k, trace->steps(), trace->events());
        const EpisodeMetrics& m = outcome.metrics;
        ResultRow& r = rows[k];
        r.city = city.meta.city;
        r.synthetic = city.meta.synthetic;
        r.method = method.name;
        r.baseline = method.baseline;
        r.uavs = job.uavs;
        r.date = FormatIsoDate(job.date);
        r.seed = job.seed;
        r.profit = m.profit;
        r.sensing_profit = m.sensing_profit;
        r.delivery_profit = m.delivery_profit;
        r.energy_cost = m.energy_cost;
        r.orders_total = m.orders_total;
        r.orders_done = m.orders_done;
        r.orders_late = m.orders_late;
        r.orders_unserved = m.orders_unserved();
        r.sensing_total = m.sensing_total;
        r.sensing_done = m.sensing_done;
        r.sensing_expired = m.sensing_expired();
        r.energy_kj = m.energy_j / 1000;
        r.upper_bound = m.upper_bound;
        r.forced_returns = m.forced_returns;
        r.uavs_stranded = m.uavs_stranded;
        for (double us : outcome.decision_us) r.decision_ms.push_back(us / 1000);
        r.decision_ms_p50 = Percentile(r.decision_ms, 50);
        r.decision_ms_p99 = Percentile(r.decision_ms, 99);
        log::Debug(
            "{} u{} {} seed {}: profit {:.0f}, orders {}/{}, sensing {}/{}, {} forced "
            "return(s), {} UAV(s) stranded",
            method.name, job.uavs, r.date, job.seed, m.profit, m.orders_done, m.orders_total,
            m.sensing_done, m.sensing_total, m.forced_returns, m.uavs_stranded);
      } catch (const Interrupted&) {
        next = jobs.size();  // the signal is raised again once the workers are done
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (first_error.empty()) {
          first_error = method.name + " on " + FormatIsoDate(job.date) + " seed " +
                        std::to_string(job.seed) + ": " + e.what();
          usage_error = dynamic_cast<const UsageError*>(&e) != nullptr;
        }
        next = jobs.size();  // stop handing out work
      }
      if (interrupt_after && ++finished == std::stoi(*interrupt_after))
        SetInterruptForTesting(SIGINT);
      if (stall) std::this_thread::sleep_for(std::chrono::milliseconds(std::stoi(*stall)));
      progress.Advance();
    }
  };
  std::vector<std::thread> pool;
  int threads = std::max(1, std::min<int>(opt.threads, static_cast<int>(jobs.size())));
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  progress.Finish();
  if (!first_error.empty()) {
    if (usage_error) throw UsageError(first_error);
    throw RuntimeError(first_error);
  }
  CheckInterrupt();

  int stranded = 0, stranded_runs = 0;
  for (const auto& r : rows) {
    stranded += r.uavs_stranded;
    stranded_runs += r.uavs_stranded > 0;
  }
  if (stranded)
    log::Info(
        "note: in {} of {} episodes, {} UAV(s) in all ran out of battery in flight (stuck against "
        "wind stronger than their airspeed); they stayed out for the rest of the day",
        stranded_runs, rows.size(), stranded);

  EvalResult result;
  result.results = rows;
  result.summary = Summarise(rows);
  result.table = FormatSummaryTable(result.summary);
  WriteFileAtomically(folder.Path("results.csv"), ResultsCsv(result.results));
  WriteFileAtomically(folder.Path("summary.csv"), SummaryCsv(result.summary));
  if (traces) traces->Finish();
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  log::Debug(
      "{} episodes ({} methods x {} fleet sizes x {} days x {} seeds) in {:.2f} s on {} "
      "thread(s)",
      jobs.size(), methods.size(), fleets.size(), days.size(), seeds.size(), result.seconds,
      threads);
  folder.Complete(
      {{"episodes", std::to_string(jobs.size())}, {"seconds", FormatFixed(result.seconds, 2)}});
  return result;
}

}  // namespace tsrl
