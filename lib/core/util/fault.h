#pragma once
// Faults injected on purpose, so tests can drive the failure paths a user meets rarely (a full
// disk, a signal at a given point). Off unless the environment variable TSRL_FAULT_INJECT names
// them, comma-separated (docs/running.md §6):
//   write-fail:SUBSTRING      writing a file whose path contains SUBSTRING fails with ENOSPC
//   interrupt-after-update:N  a training run receives SIGINT after update N
//   interrupt-after-episodes:N  eval receives SIGINT after N finished episodes
//   stall-episodes:MS         every eval episode takes MS ms longer (time to send a real signal)

#include <optional>
#include <string>
#include <string_view>

namespace tsrl {

// The argument of fault `name` when it is injected (possibly empty), else nullopt.
std::optional<std::string> InjectedFault(std::string_view name);

}  // namespace tsrl
