#include "core/util/subprocess.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <set>

#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/strings.h"

extern char** environ;

namespace tsrl {

namespace {

constexpr int kPollMs = 50;

int ExitCodeOf(int wait_status) {
  if (WIFEXITED(wait_status)) return WEXITSTATUS(wait_status);
  if (WIFSIGNALED(wait_status)) return 128 + WTERMSIG(wait_status);
  return 1;
}

std::string SystemError(const std::string& what) { return what + ": " + std::strerror(errno); }

// argv[0] as a path to exec: as given when it names a path, else the first match in PATH
// (looked up here, because the child may only make async-signal-safe calls).
std::string ExecutablePath(const std::string& name) {
  if (name.find('/') != std::string::npos) return name;
  const char* path = std::getenv("PATH");
  for (const auto& dir : Split(path ? path : "/usr/bin:/bin", ':')) {
    const std::string candidate = (dir.empty() ? "." : dir) + "/" + name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  throw RuntimeError("cannot run '" + name + "': not found in PATH");
}

// This process's environment with `extra` ("NAME=value") added or replacing entries.
std::vector<std::string> ChildEnvironment(const std::vector<std::string>& extra) {
  std::set<std::string> replaced;
  for (const auto& e : extra) replaced.insert(e.substr(0, e.find('=')));
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) {
    const std::string entry(*e);
    if (!replaced.count(entry.substr(0, entry.find('=')))) env.push_back(entry);
  }
  env.insert(env.end(), extra.begin(), extra.end());
  return env;
}

std::vector<char*> CStrings(const std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (const auto& s : strings) out.push_back(const_cast<char*>(s.c_str()));
  out.push_back(nullptr);
  return out;
}

// The file descriptors a child starts with (0, 1, 2) and the parent's ends of its pipes.
struct ChildFds {
  int in = -1, out = -1, err = -1;
  int read_out = -1, read_err = -1;

  ~ChildFds() {
    for (int fd : {in, out, err})
      if (fd >= 0) ::close(fd);
  }
};

void OpenChildFds(const ChildOutput& output, ChildFds* fds) {
  fds->in = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  if (fds->in < 0) throw RuntimeError(SystemError("cannot open /dev/null"));
  if (output.capture) {
    int out[2], err[2];
    if (::pipe2(out, O_CLOEXEC) != 0) throw RuntimeError(SystemError("cannot make a pipe"));
    if (::pipe2(err, O_CLOEXEC) != 0) {
      ::close(out[0]);
      ::close(out[1]);
      throw RuntimeError(SystemError("cannot make a pipe"));
    }
    fds->read_out = out[0];
    fds->out = out[1];
    fds->read_err = err[0];
    fds->err = err[1];
    ::fcntl(out[0], F_SETFL, O_NONBLOCK);
    ::fcntl(err[0], F_SETFL, O_NONBLOCK);
    return;
  }
  const std::string path = output.log_path.empty() ? "/dev/null" : output.log_path;
  fds->out = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fds->out < 0)
    throw RuntimeError(SystemError("cannot open '" + path + "' for a child's output"));
  fds->err = ::fcntl(fds->out, F_DUPFD_CLOEXEC, 0);  // not inherited by other children
}

// Reads what is there on `fd` into `text`; closes it (and sets -1) at its end.
void Drain(int* fd, std::string* text) {
  char buffer[4096];
  while (*fd >= 0) {
    const ssize_t n = ::read(*fd, buffer, sizeof buffer);
    if (n > 0) {
      text->append(buffer, size_t(n));
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return;
    ::close(*fd);
    *fd = -1;
  }
}

}  // namespace

ChildProcesses::~ChildProcesses() {
  if (children_.empty()) return;
  try {
    ForwardAndWait(SIGTERM);
  } catch (...) {
    // Already failing; the error being unwound is the one to report.
  }
}

pid_t ChildProcesses::Start(const std::vector<std::string>& argv, const ChildOutput& output) {
  if (argv.empty()) throw RuntimeError("cannot start a process without a command");
  const std::string executable = ExecutablePath(argv[0]);
  const std::vector<std::string> env = ChildEnvironment(output.env);
  std::vector<char*> args = CStrings(argv), envp = CStrings(env);
  ChildFds fds;
  OpenChildFds(output, &fds);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    for (int fd : {fds.read_out, fds.read_err})
      if (fd >= 0) ::close(fd);
    throw RuntimeError(SystemError("cannot start " + argv[0]));
  }
  if (pid == 0) {  // the child: only async-signal-safe calls until exec
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(fds.in, 0);
    ::dup2(fds.out, 1);
    ::dup2(fds.err, 2);
    ::execve(executable.c_str(), args.data(), envp.data());
    const char* message = "tsrl: cannot execute the child process\n";
    ssize_t ignored = ::write(2, message, std::strlen(message));
    (void)ignored;
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also here, so it holds before any signal is forwarded
  children_[pid] = Child{fds.read_out, fds.read_err, "", ""};
  return pid;
}

bool ChildProcesses::ReadOutput(int timeout_ms) {
  std::vector<pollfd> polled;
  for (const auto& [pid, child] : children_)
    for (int fd : {child.out_fd, child.err_fd})
      if (fd >= 0) polled.push_back({fd, POLLIN, 0});
  if (::poll(polled.data(), polled.size(), timeout_ms) <= 0) return false;
  for (auto& [pid, child] : children_) {
    Drain(&child.out_fd, &child.out);
    Drain(&child.err_fd, &child.err);
  }
  return true;
}

ChildExit ChildProcesses::Reap(pid_t pid, int wait_status) {
  Child& child = children_.at(pid);
  Drain(&child.out_fd, &child.out);
  Drain(&child.err_fd, &child.err);
  for (int fd : {child.out_fd, child.err_fd})
    if (fd >= 0) ::close(fd);  // a grandchild still holds the pipe: what it writes is lost
  ChildExit exit{pid, ExitCodeOf(wait_status), std::move(child.out), std::move(child.err)};
  children_.erase(pid);
  return exit;
}

std::optional<ChildExit> ChildProcesses::ReapOne() {
  for (const auto& entry : children_) {
    const pid_t pid = entry.first;
    int status = 0;
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) return Reap(pid, status);
    if (done < 0 && errno != EINTR)
      throw RuntimeError(SystemError("waiting for child process " + std::to_string(pid)));
  }
  return std::nullopt;
}

void ChildProcesses::ForwardAndWait(int signal) {
  for (const auto& entry : children_) ::kill(entry.first, signal);
  while (!children_.empty())
    if (!ReapOne()) ReadOutput(kPollMs);
}

ChildExit ChildProcesses::WaitAny() {
  if (children_.empty()) throw RuntimeError("waiting for a child process, but none runs");
  while (true) {
    std::optional<ChildExit> exit = ReapOne();
    // After a signal a child that ended most likely ended because of it: the whole wait is
    // interrupted, not failed.
    if (InterruptRequested()) {
      ForwardAndWait(InterruptSignal());
      CheckInterrupt();
    }
    if (exit) return *std::move(exit);
    ReadOutput(kPollMs);
  }
}

int RunProcess(const std::vector<std::string>& argv, const std::string& log_path) {
  ChildProcesses children;
  children.Start(argv, {log_path, false, {}});
  return children.WaitAny().code;
}

ChildExit RunCapturing(const std::vector<std::string>& argv, const std::vector<std::string>& env) {
  ChildProcesses children;
  children.Start(argv, {"", true, env});
  return children.WaitAny();
}

std::string SelfExecutable() {
  std::error_code ec;
  const auto path = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw RuntimeError("cannot find this executable (/proc/self/exe): " + ec.message());
  return path.string();
}

}  // namespace tsrl
