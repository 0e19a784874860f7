#pragma once
// The flags a sweep spec may give each stage (docs/running.md §10.1), and their checks: every
// flag of every stage, in `stages` and in `<stage>.<flag>` grid keys, is checked when the spec
// is read, as the subcommand itself would check it, so a typo stops the sweep before any cell
// runs instead of failing every cell. The table follows the subcommands' own options
// (apps/tsrl/cmd_*.cpp); a test compares it with their --help.

#include <string>
#include <vector>

#include "core/sweep/sweep_spec.h"

namespace tsrl {

// The flags of `kind` a spec may give (those the sweep sets itself, such as --out, are not).
std::vector<std::string> StageFlagNames(StageKind kind);

// Whether `flag` is an on/off flag (`true` gives it, `false` leaves it out).
bool IsSwitchFlag(StageKind kind, const std::string& flag);

// Both throw UsageError, without the spec's file and line (the caller adds them): for a flag
// the stage does not have (suggesting the nearest one), and for a value the stage would refuse
// (an unknown method, dispatcher, speed controller or split, an integer the config key refuses).
void CheckStageFlagName(StageKind kind, const std::string& flag);
void CheckStageFlag(StageKind kind, const std::string& flag, const std::string& value);

}  // namespace tsrl
