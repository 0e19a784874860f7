#include "core/sweep/stage_flags.h"

#include <algorithm>

#include "core/config/config.h"
#include "core/data/city.h"
#include "core/policy/learned_methods.h"
#include "core/policy/registry.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

enum class Takes {
  kSwitch,          // no value
  kText,            // any text (a folder, checked by the stage)
  kMethods,         // eval --baseline: registered methods, comma-separated
  kTrainingMethod,  // train-high --method: a learned method
  kSpeeds,          // eval --speed: registered speed controllers, comma-separated
  kDispatcher,      // tune-speed --dispatcher
  kSplit,           // train, val or test
  kFractions,       // numbers in (0, 1], comma-separated
  kIntegersAs,      // integers, comma-separated, each checked as config key `key`
  kIntegerAs,       // one integer checked as config key `key`
  kDays,            // one integer in [0, 100000]
};

struct FlagSpec {
  StageKind stage;
  const char* name;
  Takes takes;
  const char* key = "";
};

// In the order of each subcommand's --help.
const FlagSpec kFlags[] = {
    {StageKind::kTuneSpeed, "uavs", Takes::kIntegersAs, "uav.count"},
    {StageKind::kTuneSpeed, "dispatcher", Takes::kDispatcher},
    {StageKind::kTuneSpeed, "fractions", Takes::kFractions},
    {StageKind::kTuneSpeed, "split", Takes::kSplit},
    {StageKind::kTuneSpeed, "days", Takes::kDays},
    {StageKind::kTrainLow, "steps", Takes::kIntegerAs, "low.train.total_steps"},
    {StageKind::kTrainLow, "seed", Takes::kIntegerAs, "low.train.seed"},
    {StageKind::kTrainHigh, "method", Takes::kTrainingMethod},
    {StageKind::kTrainHigh, "variant", Takes::kTrainingMethod},
    {StageKind::kTrainHigh, "allow-incomplete", Takes::kSwitch},
    {StageKind::kTrainHigh, "teacher-memo", Takes::kText},
    {StageKind::kTrainHigh, "steps", Takes::kIntegerAs, "high.train.total_steps"},
    {StageKind::kTrainHigh, "seed", Takes::kIntegerAs, "high.train.seed"},
    {StageKind::kEval, "models", Takes::kText},
    {StageKind::kEval, "baseline", Takes::kMethods},
    {StageKind::kEval, "speed", Takes::kSpeeds},
    {StageKind::kEval, "uavs", Takes::kIntegersAs, "uav.count"},
    {StageKind::kEval, "split", Takes::kSplit},
    {StageKind::kEval, "days", Takes::kDays},
    {StageKind::kEval, "sample", Takes::kSwitch},
    {StageKind::kEval, "allow-incomplete", Takes::kSwitch},
};
// Every subcommand's logging switches.
const char* const kCommonSwitches[] = {"verbose", "quiet"};

const FlagSpec* FindFlag(StageKind kind, const std::string& flag) {
  for (const FlagSpec& f : kFlags)
    if (f.stage == kind && f.name == flag) return &f;
  for (const char* name : kCommonSwitches)
    if (flag == name) {
      static const FlagSpec kSwitch{StageKind::kEval, "", Takes::kSwitch};
      return &kSwitch;
    }
  return nullptr;
}

std::string UnknownFlag(StageKind kind, const std::string& flag) {
  const std::vector<std::string> names = StageFlagNames(kind);
  std::string message = "stage '" + std::string(StageName(kind)) + "' has no flag '" + flag + "'";
  const auto nearest = std::min_element(
      names.begin(), names.end(),
      [&](const auto& a, const auto& b) { return EditDistance(flag, a) < EditDistance(flag, b); });
  if (nearest != names.end() &&
      EditDistance(flag, *nearest) <= std::max<int>(2, int(flag.size()) / 3))
    message += "; did you mean '" + *nearest + "'?";
  return message + " (its flags: " + Join(names, ", ") + ")";
}

std::vector<std::string> Items(const std::string& value, const std::string& option) {
  std::vector<std::string> items;
  for (const auto& part : Split(value, ','))
    if (!Trim(part).empty()) items.emplace_back(Trim(part));
  if (items.empty()) throw UsageError(option + " needs a value");
  return items;
}

void CheckOneOf(const std::string& item, const std::vector<std::string>& names,
                const std::string& option, const std::string& what) {
  if (std::find(names.begin(), names.end(), item) == names.end())
    throw UsageError(option + ": '" + item + "' is not a registered " + what + " (" +
                     Join(names, ", ") + ")");
}

void CheckValue(const FlagSpec& spec, const std::string& option, const std::string& value) {
  switch (spec.takes) {
    case Takes::kSwitch:
      if (value != "true" && value != "false")
        throw UsageError(option + " is an on/off flag: give true or false, not '" + value + "'");
      return;
    case Takes::kText:
      (void)Items(value, option);
      return;
    case Takes::kMethods:
      for (const auto& m : Items(value, option)) (void)FindMethod(m);
      return;
    case Takes::kTrainingMethod:
      (void)FindLearnedMethod(value);
      return;
    case Takes::kSpeeds:
      for (const auto& s : Items(value, option))
        CheckOneOf(s, SpeedControllerNames(), option, "speed controller");
      return;
    case Takes::kDispatcher:
      CheckOneOf(value, DispatcherNames(), option, "dispatcher");
      return;
    case Takes::kSplit:
      (void)ParseSplit(value);
      return;
    case Takes::kFractions:
      for (const auto& f : Items(value, option)) {
        const auto v = ParseDouble(f);
        if (!v || *v <= 0 || *v > 1)
          throw UsageError(option + ": '" + f + "' is not a number in (0, 1]");
      }
      return;
    case Takes::kIntegersAs:
      for (const auto& n : Items(value, option)) (void)ParseIntegerAs(spec.key, n, option);
      return;
    case Takes::kIntegerAs:
      (void)ParseIntegerAs(spec.key, value, option);
      return;
    case Takes::kDays:
      (void)ParseIntegerIn(value, 0, 100000, option);
      return;
  }
}

}  // namespace

std::vector<std::string> StageFlagNames(StageKind kind) {
  std::vector<std::string> names;
  for (const FlagSpec& f : kFlags)
    if (f.stage == kind) names.push_back(f.name);
  if (kind != StageKind::kCity)
    names.insert(names.end(), std::begin(kCommonSwitches), std::end(kCommonSwitches));
  return names;
}

bool IsSwitchFlag(StageKind kind, const std::string& flag) {
  const FlagSpec* spec = FindFlag(kind, flag);
  return spec && spec->takes == Takes::kSwitch;
}

void CheckStageFlagName(StageKind kind, const std::string& flag) {
  if (kind == StageKind::kCity || !FindFlag(kind, flag)) throw UsageError(UnknownFlag(kind, flag));
}

void CheckStageFlag(StageKind kind, const std::string& flag, const std::string& value) {
  CheckStageFlagName(kind, flag);
  const FlagSpec* spec = FindFlag(kind, flag);
  const std::string option = std::string(StageName(kind)) + " --" + flag;
  if (spec->takes != Takes::kSwitch && value == "true")
    throw UsageError(option + " needs a value, not true");
  try {
    CheckValue(*spec, option, value);
  } catch (const UsageError& e) {
    const std::string message = e.what();
    if (message.rfind(option, 0) == 0) throw;
    if (message.rfind("--" + flag, 0) == 0)  // "--method must be one of ..."
      throw UsageError(std::string(StageName(kind)) + " " + message);
    throw UsageError(option + ": " + message);  // e.g. the registry's "unknown method 'X'"
  }
}

}  // namespace tsrl
