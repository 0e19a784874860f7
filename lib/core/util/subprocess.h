#pragma once
// Child processes for the sweep (docs/running.md §10): each stage and each cell is its own tsrl
// process, because libtorch's seed and thread pool are process-wide.

#include <sys/types.h>

#include <string>
#include <vector>

namespace tsrl {

// Starts `argv` (argv[0] a path) with stdin from /dev/null and stdout and stderr appended to
// `log_path`. The child gets SIGTERM when this process dies, so a killed sweep leaves no
// orphans. Throws RuntimeError when the process cannot be started.
pid_t StartProcess(const std::vector<std::string>& argv, const std::string& log_path);

// The exit code of a finished child as a shell reports it: its status, or 128 + the signal.
int ExitCodeOf(int wait_status);

// Waits for `pid`; on an interrupt of this process, forwards the signal to the child, waits for
// it and throws Interrupted.
int WaitProcess(pid_t pid);

// Runs `argv` to the end (StartProcess + WaitProcess).
int RunProcess(const std::vector<std::string>& argv, const std::string& log_path);

// The path of this executable (/proc/self/exe), to start more of itself.
std::string SelfExecutable();

}  // namespace tsrl
