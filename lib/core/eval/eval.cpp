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
#include <optional>
#include <set>
#include <thread>

#include "core/eval/episode.h"
#include "core/eval/trace.h"
#include "core/infer/low_model.h"
#include "core/policy/learned_methods.h"
#include "core/policy/model_card.h"
#include "core/policy/model_store.h"
#include "core/policy/registry.h"
#include "core/policy/rollout.h"
#include "core/sim/scenario.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/fault.h"
#include "core/util/folder_lock.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"
#include "core/util/progress.h"
#include "core/util/strings.h"
#include "core/util/worker_pool.h"

namespace tsrl {

namespace {

struct MethodRun {
  std::string name;
  std::string dispatcher, speed;
  bool baseline = true;
  ComponentContext context;
  std::optional<uint64_t> train_seed;  // the training run flown (learned methods)
  int runs = 1;                        // training runs of this method in the eval
  bool plans = false;  // a planner (methods.md §17): its episodes play one at a time, forking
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

// high.train.seed of a trained folder, from the config it was trained with.
uint64_t TrainSeedOf(const std::string& dir) {
  const std::string path = JoinPath(dir, "config.yaml");
  if (!FileExists(path))
    throw UsageError(dir +
                     " has no config.yaml: its training seed is unknown (train-high writes "
                     "it)");
  return LoadConfigOver(path, {}, {}).high.train.seed;
}

// A run folder seed-<s> under --models: a folder (or a link to one) holding the run trained with
// seed s. Anything else is refused naming it: skipped, it would silently leave a run out of the
// method's; another seed's run would be counted under the wrong seed.
void CheckSeedFolder(const std::filesystem::path& path, uint64_t seed) {
  const std::string where = path.string();
  const std::string layout = "a training run folder seed-<s> holds the train-high run of seed s";
  std::error_code ec;
  const std::filesystem::file_type type = std::filesystem::status(path, ec).type();
  if (type == std::filesystem::file_type::not_found)
    throw UsageError(where + " is a symbolic link to nothing; " + layout);
  if (ec) throw UsageError(where + " cannot be read (" + ec.message() + "); " + layout);
  if (type != std::filesystem::file_type::directory)
    throw UsageError(where + " is not a folder; " + layout);
  const uint64_t trained = TrainSeedOf(where);
  if (trained != seed)
    throw UsageError(where + " holds the run of high.train.seed " + std::to_string(trained) +
                     " (its config.yaml), not " + std::to_string(seed) + "; " + layout);
}

// The training runs in <models_dir>/<train-high --method>: the folder itself when it holds a
// model.yaml, else its seed-<s> folders (docs/running.md §14), in seed order.
std::vector<std::string> TrainedRunsIn(const std::string& dir) {
  const bool single = FileExists(JoinPath(dir, "model.yaml"));
  std::vector<std::pair<uint64_t, std::string>> seeded;
  std::error_code ec;
  if (std::filesystem::is_directory(dir, ec))
    for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
      const std::string name = entry.path().filename().string();
      if (name.rfind("seed-", 0) != 0) continue;
      const auto seed = ParseInt(name.substr(5));
      if (!seed || *seed < 0 || std::to_string(*seed) != name.substr(5))
        throw UsageError(entry.path().string() + ": a training run folder is seed-<integer>");
      seeded.emplace_back(uint64_t(*seed), entry.path().string());
    }
  if (single && !seeded.empty())
    throw UsageError(dir + " holds both a model.yaml and seed-* training runs: keep one layout");
  if (single) return {dir};
  std::sort(seeded.begin(), seeded.end());
  std::vector<std::string> dirs;
  for (const auto& [seed, path] : seeded) {
    CheckSeedFolder(path, seed);
    dirs.push_back(path);
  }
  return dirs;
}

// The trained folders of a learned method named in --baseline that no --model gave:
// <models_dir>/<train-high --method> or its seed-* runs, whose model.yaml must name the method.
std::vector<std::string> FindTrainedModels(const MethodSpec& spec, const std::string& models_dir,
                                           const std::string& data_dir) {
  const std::string how = "train it with `tsrl train-high --method " + spec.train_method +
                          " --data " + data_dir + " --low LOW --out " +
                          (models_dir.empty() ? std::string("runs") : models_dir) + "/" +
                          spec.train_method + "`";
  if (models_dir.empty())
    throw UsageError("method " + spec.name + " needs a trained dispatcher: give --model DIR or " +
                     "--models DIR, or " + how);
  const std::string dir = JoinPath(models_dir, spec.train_method);
  const std::vector<std::string> dirs = TrainedRunsIn(dir);
  if (dirs.empty())
    throw UsageError("method " + spec.name + " needs a trained dispatcher: looked in " + dir +
                     " (no model.yaml, no seed-*/model.yaml); " + how);
  for (const auto& run : dirs) {
    ModelCard card = ReadCheckedModelCard(run);
    if (ToLower(card.method) != ToLower(spec.model))
      throw UsageError("method " + spec.name + ": " + run + "/model.yaml is a " + card.method +
                       " model, not " + spec.model + "; " + how);
  }
  return dirs;
}

// How a trained folder started, as its label says it: "" for the default (a clone of SFG), or
// " (scratch)" for one trained without cloning (high.train.init = random, the paper's own
// protocol), " (rollout teacher)" for a clone of the Rollout planner (high.train.teacher =
// rollout). Each is tabulated apart: "TSRL (scratch)", "TSRL (rollout teacher)".
std::string TrainingSuffix(const std::string& dir) {
  const std::string path = JoinPath(dir, "config.yaml");
  if (!FileExists(path)) return "";
  const HighTrainConfig train = LoadConfigOver(path, {}, {}).high.train;
  if (train.init == HighInit::kRandom) return std::string(kScratchSuffix);
  if (train.teacher == Teacher::kRollout) return std::string(kRolloutTeacherSuffix);
  return "";
}

// Keys that do not change what a run learns: how tables are computed, how weather is fetched.
bool TrainingIrrelevant(const std::string& key) {
  return key == "high.train.seed" || key.rfind("stats.", 0) == 0 || key == "weather.base_url" ||
         key == "weather.timeout_s" || key == "weather.retries" || key == "weather.backoff_s";
}

// Several folders of one method are its training runs: the same config but for the training
// seed, each seed once. Anything else is two methods under one name, and would be averaged.
void CheckTrainingRuns(const std::string& method, const std::vector<std::string>& dirs) {
  if (dirs.size() < 2) return;
  for (const auto& dir : dirs) (void)TrainSeedOf(dir);  // each has a config.yaml
  const Config first = LoadConfigOver(JoinPath(dirs[0], "config.yaml"), {}, {});
  std::set<uint64_t> seeds = {first.high.train.seed};
  for (size_t k = 1; k < dirs.size(); ++k) {
    const Config other = LoadConfigOver(JoinPath(dirs[k], "config.yaml"), {}, {});
    std::vector<std::string> differ;
    for (const auto& key : ConfigKeys())
      if (!TrainingIrrelevant(key) && ConfigValueText(first, key) != ConfigValueText(other, key))
        differ.push_back(key);
    if (!differ.empty())
      throw UsageError(method + ": " + dirs[k] + " and " + dirs[0] +
                       " are not training runs of one config (they differ in " +
                       Join(differ, ", ") +
                       "); evaluate them as separate methods, each in an eval of its own");
    if (!seeds.insert(other.high.train.seed).second)
      throw UsageError(method + ": " + dirs[k] + " has the training seed " +
                       std::to_string(other.high.train.seed) +
                       " of another of its folders: the same run twice");
  }
}

// The methods of an eval, in command-line order, then the --model folders no --baseline name
// took. A learned method named in --baseline flies every --model folder whose model.yaml names
// it, else <--models>/<its train-high --method> (one run or its seed-* runs); each training run
// is a MethodRun of its own with the method's name.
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
    MethodRun m;
    m.name = name;
    m.dispatcher = dispatcher;
    m.speed = speed;
    m.baseline = baseline;
    m.context.model_dir = model_dir;
    m.context.low_dir = opt.low_dir.empty() ? trained_low_dir : opt.low_dir;
    m.context.tuned_dir = opt.tuned_dir;
    m.context.sample = opt.sample;
    if (!model_dir.empty()) m.train_seed = TrainSeedOf(model_dir);
    return m;
  };
  // One MethodRun per training run; the runs of a method are checked to be one config's. Runs
  // trained from scratch are a method of their own, "TSRL (scratch)".
  std::vector<MethodRun> methods;
  auto add_runs = [&](const std::string& name, const std::string& dispatcher,
                      const std::string& speed, bool baseline,
                      const std::vector<std::string>& dirs) {
    for (const std::string& suffix :
         {std::string(), std::string(kScratchSuffix), std::string(kRolloutTeacherSuffix)}) {
      std::vector<std::string> group;
      for (const auto& dir : dirs)
        if (TrainingSuffix(dir) == suffix) group.push_back(dir);
      if (group.empty()) continue;
      const std::string label = name + suffix;
      CheckTrainingRuns(label, group);
      for (const auto& dir : group) {
        const ModelCard card = ReadCheckedModelCard(dir);
        methods.push_back(make_run(label, dispatcher, speed, baseline, dir, card.low_dir));
        methods.back().runs = static_cast<int>(group.size());
      }
    }
  };
  std::set<std::string> named;  // one entry per method, however it is spelled
  for (const auto& name : opt.baselines) {
    const MethodSpec& spec = FindMethod(name);
    if (!named.insert(spec.name).second) {
      log::Warn("--baseline names {} twice ({}): evaluated once", spec.name, name);
      continue;
    }
    if (!spec.learned()) {
      methods.push_back(make_run(spec.name, spec.dispatcher, spec.speed, spec.baseline, "", ""));
      continue;
    }
    std::vector<std::string> dirs;
    for (auto& f : folders) {
      if (ToLower(f.card.method) != ToLower(spec.model)) continue;
      dirs.push_back(f.dir);
      f.taken = f.taken || spec.name == f.card.method;
    }
    // --models supplies the runs no --model gave (a --model trained from scratch, or taught by
    // Rollout, is another method's run: "DECO (scratch)" beside DECO).
    const bool cloned_given = std::any_of(dirs.begin(), dirs.end(),
                                          [](const auto& d) { return TrainingSuffix(d).empty(); });
    if (dirs.empty() || (!cloned_given && !opt.models_dir.empty())) {
      for (const auto& dir : FindTrainedModels(spec, opt.models_dir, opt.data_dir))
        if (!seen_dirs.count(std::filesystem::weakly_canonical(dir).string()))
          dirs.push_back(dir);  // not also given by --model
    }
    add_runs(spec.name, spec.dispatcher, spec.speed, spec.baseline, dirs);
  }
  std::vector<std::string> order;  // untaken folders' methods, first appearance first
  std::map<std::string, std::vector<const TrainedFolder*>> untaken;
  for (const auto& f : folders)
    if (!f.taken) {
      const std::string label = f.card.method + TrainingSuffix(f.dir);
      if (!untaken.count(label)) order.push_back(label);
      untaken[label].push_back(&f);
    }
  for (const auto& method : order) {
    if (!named.insert(method).second)
      throw UsageError("--model " + untaken[method][0]->dir + " is a " + method + " folder, and " +
                       method + " is already evaluated from other folders");
    const ModelCard& card = untaken[method][0]->card;
    std::vector<std::string> dirs;
    for (const TrainedFolder* f : untaken[method]) dirs.push_back(f->dir);
    add_runs(card.method, card.dispatcher, card.speed, card.baseline, dirs);
  }
  return methods;
}

// The option that named a trained folder, for messages: --model, or --models that found it.
std::string ModelOption(const EvalOptions& opt, const std::string& model_dir) {
  const bool given =
      std::find(opt.model_dirs.begin(), opt.model_dirs.end(), model_dir) != opt.model_dirs.end();
  return given ? "--model" : "--models";
}

// The methods RunEval plays, each checked: its folders complete, its speed controller given, its
// dispatcher built once (so a method that cannot be built fails before any episode is played).
// A folder trained in another city than `data_city`, the --data folder's own (which --config
// and --set do not change), is logged; "" logs nothing.
// A planner's row: played one episode at a time, and, when its forks see the episode's own
// future, labelled "(clairvoyant)" (before any +speed) and never a baseline, whatever its name.
void LabelPlanner(const PlanSpec& plan, MethodRun* m) {
  m->plans = true;
  if (plan.future != FutureKind::kClairvoyant) return;
  m->baseline = false;
  if (m->name.find(kClairvoyantSuffix) != std::string::npos) return;
  const size_t speed = m->name.find('+');
  m->name.insert(speed == std::string::npos ? m->name.size() : speed, kClairvoyantSuffix);
}

std::vector<MethodRun> CheckedMethods(const EvalOptions& opt, ModelStore* models,
                                      const std::string& data_city) {
  for (const auto& speed : opt.speeds) {
    auto names = SpeedControllerNames();
    if (std::find(names.begin(), names.end(), speed) == names.end())
      throw UsageError("--speed '" + speed + "' is not a registered speed controller (" +
                       Join(names, ", ") + ")");
  }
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
        if (std::none_of(flown.begin(), flown.end(), [&](const MethodRun& f) {
              return f.name == r.name && f.train_seed == r.train_seed;
            }))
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
  const bool warn = !data_city.empty();
  std::set<std::string> warned;  // each folder's city is checked once
  for (const auto& m : methods) {
    if (!m.context.model_dir.empty()) {
      RequireCompleteRun(m.context.model_dir, ModelOption(opt, m.context.model_dir),
                         opt.allow_incomplete);
      if (warn && warned.insert(m.context.model_dir).second)
        WarnIfOtherCity(ReadModelCard(m.context.model_dir).city, data_city,
                        m.name + " (" + m.context.model_dir + ")");
    }
    if (warn && m.speed == "learned" && warned.insert(m.context.low_dir).second)
      WarnIfOtherCity(ReadLowModelCard(m.context.low_dir).city, data_city,
                      "the velocity controller " + m.context.low_dir);
  }
  for (auto& m : methods) {
    m.context.models = models;
    try {  // a method that cannot be built fails now, not after the others' episodes
      Config config = opt.config;
      m.context.config = &config;
      const std::unique_ptr<Dispatcher> dispatcher = MakeDispatcher(m.dispatcher, m.context);
      m.context.config = nullptr;
      if (const PlanSpec* plan = dispatcher->plan_spec()) LabelPlanner(*plan, &m);
    } catch (const UsageError& e) {
      throw UsageError("method " + m.name + ": " + e.what());
    }
  }
  for (size_t a = 0; a < methods.size(); ++a)
    for (size_t b = a + 1; b < methods.size(); ++b)
      if (methods[a].name == methods[b].name && methods[a].train_seed == methods[b].train_seed)
        throw UsageError("two methods would both be " + methods[a].name +
                         " (rollout.future = clairvoyant makes Rollout the clairvoyant "
                         "reference): evaluate one of them");
  return methods;
}

// stats.reference as the tables spell it ("sfg" is SFG), "" for none.
std::string ReferenceMethod(const Config& config) {
  if (ToLower(config.stats.reference) == "none") return "";
  try {
    return FindMethod(config.stats.reference).name;
  } catch (const UsageError& e) {
    throw UsageError(std::string("stats.reference: ") + e.what());
  }
}

// results.csv's row of one episode.
void FillResultRow(const City& city, const MethodRun& method, const Job& job,
                   const EpisodeOutcome& outcome, ResultRow* row) {
  const EpisodeMetrics& m = outcome.metrics;
  ResultRow& r = *row;
  r.city = city.meta.city;
  r.synthetic = city.meta.synthetic;
  r.method = method.name;
  r.baseline = method.baseline;
  r.speed = method.speed;
  r.uavs = job.uavs;
  r.date = FormatIsoDate(job.date);
  r.seed = job.seed;
  r.train_seed = method.train_seed;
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
}

// The out folder is staged: a run that fails or is interrupted leaves it as it was.
RunFolderOptions OutFolderOptions(const EvalOptions& opt) {
  RunFolderOptions options = RunFolderOptions::Staged();
  options.out_option = opt.out_option;
  return options;
}

}  // namespace

void CheckEvalInputs(const EvalOptions& options) {
  ModelStore models;
  (void)CheckedMethods(options, &models, /*data_city=*/"");
  if (!options.out_dir.empty())
    RequireOwnFolder(options.out_dir, options.run.command, OutFolderOptions(options));
}

EvalResult RunEval(const EvalOptions& opt) {
  auto t_start = std::chrono::steady_clock::now();
  if (opt.data_dir.empty()) throw UsageError("eval needs --data DIR (a city folder)");
  if (opt.out_dir.empty()) throw UsageError("eval needs --out DIR");
  if (opt.baselines.empty() && opt.model_dirs.empty() && opt.extra_rows.empty())
    throw UsageError("eval needs --baseline NAMES and/or --model DIR");
  const Config& base = opt.config;
  const ScenarioSource source = opt.city ? ScenarioSource(base, opt.city, opt.weather)
                                         : ScenarioSource::FromCityFolder(base, opt.data_dir);
  ModelStore models;
  std::vector<MethodRun> methods = CheckedMethods(opt, &models, source.city().meta.city);
  (void)ReferenceMethod(base);  // an unknown name fails before any episode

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
  RunFolder folder(opt.out_dir, base, run, OutFolderOptions(opt));

  std::vector<Job> jobs;
  for (size_t m = 0; m < methods.size(); ++m)
    for (int n : fleets)
      for (Date d : days)
        for (uint64_t s : seeds) jobs.push_back({m, n, d, s});

  std::vector<ResultRow> rows(jobs.size());
  std::atomic<size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex error_mutex;
  std::string first_error;
  bool usage_error = false;
  Progress progress("eval", static_cast<int64_t>(jobs.size()), "episodes");
  const City& city = source.city();
  std::unique_ptr<TraceWriter> traces;
  FolderLock trace_lock;
  if (!opt.trace_dir.empty()) {
    trace_lock = FolderLock(opt.trace_dir, "eval --trace", "--trace");
    std::vector<std::string> folder_of_job;
    for (const Job& job : jobs) {
      const MethodRun& m = methods[job.method];
      // Several training runs of a method: one folder each (TSRL_seed-1_u20).
      const std::string run =
          m.runs > 1 && m.train_seed ? "_seed-" + std::to_string(*m.train_seed) : "";
      folder_of_job.push_back(FolderName(m.name) + run + "_u" + std::to_string(job.uavs));
    }
    traces = std::make_unique<TraceWriter>(opt.trace_dir, std::move(folder_of_job));
  }
  // Fault injection for the tests of the signal path: an interrupt after N episodes, or every
  // episode made to last N ms longer so there is time to send a real signal.
  const auto interrupt_after = InjectedFault("interrupt-after-episodes");
  const auto stall = InjectedFault("stall-episodes");
  std::atomic<int> finished{0};

  // One episode, k of `jobs`; a planner's forks run on `fork_pool`.
  auto play_job = [&](size_t k, WorkerPool* fork_pool) {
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
      if (method.plans)
        runner.EnablePlanning(
            {&source, [&] { return MakeSpeedController(method.speed, context); }, fork_pool});
      DayScenario day = source.Make(job.date, job.seed);
      std::unique_ptr<TraceRecorder> trace;
      if (traces) trace = std::make_unique<TraceRecorder>(day);
      EpisodeOutcome outcome = runner.Run(day, trace.get());
      if (trace) traces->Add(k, trace->steps(), trace->events());
      FillResultRow(city, method, job, outcome, &rows[k]);
    } catch (const Interrupted&) {
      stop = true;  // the signal is raised again once the workers are done
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (first_error.empty()) {
        first_error = method.name + " on " + FormatIsoDate(job.date) + " seed " +
                      std::to_string(job.seed) + ": " + e.what();
        usage_error = dynamic_cast<const UsageError*>(&e) != nullptr;
      }
      stop = true;  // stop handing out work
    }
    if (interrupt_after && ++finished == std::stoi(*interrupt_after))
      SetInterruptForTesting(SIGINT);
    if (stall) std::this_thread::sleep_for(std::chrono::milliseconds(std::stoi(*stall)));
    progress.Advance();
  };
  // The planners' episodes one after another, each forking on every thread; the other
  // methods' episodes side by side, one per thread.
  std::vector<size_t> planned, played;
  for (size_t k = 0; k < jobs.size(); ++k)
    (methods[jobs[k].method].plans ? planned : played).push_back(k);
  auto worker = [&] {
    for (size_t i = next++; i < played.size() && !stop; i = next++) play_job(played[i], nullptr);
  };
  std::vector<std::thread> pool;
  int threads = std::max(1, std::min<int>(opt.threads, static_cast<int>(played.size())));
  for (int t = 0; t < threads && !played.empty(); ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (!planned.empty()) {
    WorkerPool forks(opt.threads);
    for (size_t i = 0; i < planned.size() && !stop; ++i) play_job(planned[i], &forks);
  }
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

  rows.insert(rows.end(), opt.extra_rows.begin(), opt.extra_rows.end());
  EvalResult result;
  result.results = rows;
  result.summary = Summarise(rows, {base.stats.bootstrap_reps, base.stats.bootstrap_seed},
                             ReferenceMethod(base));
  result.table = FormatSummaryTable(result.summary);
  WriteFileAtomically(folder.Path("results.csv"), ResultsCsv(result.results));
  WriteFileAtomically(folder.Path("summary.csv"), SummaryCsv(result.summary));
  WriteFileAtomically(
      folder.Path("runs.csv"),
      RunsCsv(SummariseRuns(rows, {base.stats.bootstrap_reps, base.stats.bootstrap_seed})));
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
