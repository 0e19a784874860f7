#pragma once
// Child processes (docs/running.md §10.4): each sweep stage and each cell is its own tsrl
// process, because libtorch's seed and thread pool are process-wide; sbatch is one too. A child
// is started from its argv, never through a shell, so no argument is ever re-parsed.
//
// Every child runs in its own process group, so a Ctrl-C at the terminal reaches only this
// process, which forwards it to each child exactly once (a child that got the signal twice
// would end at once, without marking its run folder). A child gets SIGTERM when this process
// dies, so a killed sweep leaves no orphans.

#include <sys/types.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace tsrl {

// Where a child's output goes and what it gets besides this process's environment.
struct ChildOutput {
  // stdout and stderr appended to this file; "" with `capture` false means /dev/null.
  std::string log_path;
  bool capture = false;          // stdout and stderr kept in ChildExit::out / err instead
  std::vector<std::string> env;  // extra "NAME=value" entries
};

struct ChildExit {
  pid_t pid = -1;
  int code = 0;          // as a shell reports it: the exit status, or 128 + the signal
  std::string out, err;  // with ChildOutput::capture
};

// The children one loop waits for: a local sweep's cells, a cell's stage, sbatch.
class ChildProcesses {
 public:
  ChildProcesses() = default;
  // Children still running (this process is failing) get SIGTERM and are waited for.
  ~ChildProcesses();
  ChildProcesses(const ChildProcesses&) = delete;
  ChildProcesses& operator=(const ChildProcesses&) = delete;

  // Starts `argv` (argv[0] a path, or a name looked up in PATH) with stdin from /dev/null.
  // Throws RuntimeError when it cannot be started.
  pid_t Start(const std::vector<std::string>& argv, const ChildOutput& output = {});

  // Waits until one child ends and returns it. When SIGINT, SIGTERM or SIGHUP reaches this
  // process (polled every 50 ms), the same signal is forwarded to every running child, they are
  // waited for, and Interrupted is thrown; so it is when a child ends after the signal.
  ChildExit WaitAny();

  size_t running() const { return children_.size(); }

 private:
  struct Child {
    int out_fd = -1, err_fd = -1;
    std::string out, err;
  };
  bool ReadOutput(int timeout_ms);
  std::optional<ChildExit> ReapOne();
  ChildExit Reap(pid_t pid, int wait_status);
  void ForwardAndWait(int signal);

  std::map<pid_t, Child> children_;
};

// Runs `argv` to its end, stdout and stderr appended to `log_path`; returns the exit code.
int RunProcess(const std::vector<std::string>& argv, const std::string& log_path);
// Runs `argv` to its end with its output captured (e.g. `sbatch --parsable`).
ChildExit RunCapturing(const std::vector<std::string>& argv,
                       const std::vector<std::string>& env = {});

// The path of this executable (/proc/self/exe), to start more of itself.
std::string SelfExecutable();

}  // namespace tsrl
