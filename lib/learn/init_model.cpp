#include "learn/init_model.h"

#include <fmt/format.h>

#include <filesystem>

#include "core/infer/low_model.h"
#include "core/infer/weights.h"
#include "core/policy/learned_methods.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/strings.h"
#include "learn/learners.h"
#include "learn/low_policy.h"
#include "learn/ppo_run.h"

namespace tsrl {

namespace {

constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;

void WriteUntrainedLow(const Config& c, const std::string& dir) {
  constexpr int kF = SpeedObservation::kFeatures;
  SeedNetworkInit(c.low.train.seed, "low-init");
  LowPolicy policy(kF, c.low.hidden, c.low.train.init_log_std);
  WeightFile w;
  ExportLowPolicy(policy, RunningMeanStd(kF), &w);
  w.Save(JoinPath(dir, "policy.bin"));
  LowModelCard card;
  card.info = {kF, c.low.hidden, c.low.min_speed_fraction, c.low.plan_speed_fraction,
               c.low.safety_cap};
  card.city = c.city.name;
  WriteLowModelCard(dir, card);
}

void WriteUntrainedDispatcher(const LearnedMethod& method, const Config& c,
                              const std::string& low_dir, const std::string& dir) {
  SeedNetworkInit(c.high.train.seed, "high-init");
  std::unique_ptr<DispatchLearner> learner = MakeLearner(method, c);
  ModelCard card = CardFor(method, c);
  if (!low_dir.empty()) card.low_dir = std::filesystem::absolute(low_dir).string();
  ExportModelFolder(*learner, RunningMeanStd(kFu), RunningMeanStd(kFz), RunningMeanStd(kFg), card,
                    dir);
}

}  // namespace

std::string RunInitModel(const InitModelOptions& o) {
  if (o.method.empty()) throw UsageError("init-model needs --method NAME (or low)");
  if (o.out_dir.empty()) throw UsageError("init-model needs --out DIR");
  const bool low = ToLower(Trim(o.method)) == "low";
  const LearnedMethod* method = low ? nullptr : &FindLearnedMethod(o.method);
  if (!low && !o.low_dir.empty()) ReadLowModelCard(o.low_dir);  // a controller, or exit 2
  // The staged commit adds files: a folder of the other kind would keep its card beside the
  // new weights.
  const char* other = low ? "model.yaml" : "low.yaml";
  if (FileExists(JoinPath(o.out_dir, other)))
    throw UsageError("'" + o.out_dir + "' holds an untrained " +
                     (low ? "dispatcher" : "velocity controller") + " (" + other + "); write the " +
                     (low ? "controller" : "dispatcher") + " into another --out");
  const Config config = low ? o.config : MethodConfig(*method, o.config, o.run.overrides);
  RunFolder folder(o.out_dir, config, o.run, RunFolderOptions::Staged());
  if (low)
    WriteUntrainedLow(config, folder.work_dir());
  else
    WriteUntrainedDispatcher(*method, config, o.low_dir, folder.work_dir());
  folder.Complete({{"untrained", "true"}, {"method", low ? "low" : method->name}});
  return fmt::format("init-model: an untrained {} -> {}\n",
                     low ? std::string("velocity controller") : method->label, o.out_dir);
}

}  // namespace tsrl
