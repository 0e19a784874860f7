#include "core/util/subprocess.h"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <thread>

#include "core/util/error.h"
#include "core/util/interrupt.h"

namespace tsrl {

pid_t StartProcess(const std::vector<std::string>& argv, const std::string& log_path) {
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0)
    throw RuntimeError("cannot open '" + log_path +
                       "' for a child's output: " + std::strerror(errno));
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd);
    throw RuntimeError(std::string("cannot start a process: ") + std::strerror(errno));
  }
  if (pid == 0) {  // the child: only async-signal-safe calls until exec
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, 0);
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    ::execv(args[0], args.data());
    const char* message = "tsrl: cannot execute the child process\n";
    ssize_t ignored = ::write(2, message, std::strlen(message));
    (void)ignored;
    ::_exit(127);
  }
  ::close(log_fd);
  return pid;
}

int ExitCodeOf(int wait_status) {
  if (WIFEXITED(wait_status)) return WEXITSTATUS(wait_status);
  if (WIFSIGNALED(wait_status)) return 128 + WTERMSIG(wait_status);
  return 1;
}

int WaitProcess(pid_t pid) {
  int status = 0;
  while (true) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) return ExitCodeOf(status);
    if (done < 0 && errno != EINTR)
      throw RuntimeError(std::string("waiting for a child process: ") + std::strerror(errno));
    if (InterruptRequested()) {
      ::kill(pid, InterruptSignal());
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      CheckInterrupt();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

int RunProcess(const std::vector<std::string>& argv, const std::string& log_path) {
  return WaitProcess(StartProcess(argv, log_path));
}

std::string SelfExecutable() {
  char path[4096];
  const ssize_t n = ::readlink("/proc/self/exe", path, sizeof path - 1);
  if (n <= 0) throw RuntimeError("cannot find this executable (/proc/self/exe)");
  return std::string(path, n);
}

}  // namespace tsrl
