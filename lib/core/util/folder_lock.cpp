#include "core/util/folder_lock.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

#include "core/util/atomic_file.h"
#include "core/util/civil_time.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/log.h"

namespace tsrl {

namespace {

std::string ReadHolder(int fd) {
  char buf[512];
  ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
  if (n <= 0) return "";
  std::string text(buf, n);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

// Whether this process now holds the lock; false when another one does.
bool TryLock(int fd, const std::string& path) {
  if (::flock(fd, LOCK_EX | LOCK_NB) == 0) return true;
  if (errno == EWOULDBLOCK || errno == EINTR) return false;
  throw RuntimeError("cannot lock '" + path + "': " + std::strerror(errno));
}

// Polls until this process holds the lock on `fd`, logging `waiting()` once if it has to wait:
// flock(LOCK_EX) would block through a signal (the kernel restarts it), and a wait must stay
// interruptible (CheckInterrupt throws Interrupted).
template <typename Message>
void PollForLock(int fd, const std::string& path, Message waiting) {
  bool told = false;
  while (!TryLock(fd, path)) {
    if (!told) log::Info("{}", waiting());
    told = true;
    CheckInterrupt();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

}  // namespace

int FolderLock::Open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0)
    throw RuntimeError("cannot open the lock file '" + path + "': " + std::strerror(errno));
  return fd;
}

FolderLock::FolderLock(const std::string& dir, const std::string& command,
                       const std::string& option) {
  EnsureDirectory(dir);
  const std::string path = JoinPath(dir, ".lock");
  fd_ = Open(path);
  try {
    if (!TryLock(fd_, path)) {
      const std::string holder = ReadHolder(fd_);
      throw UsageError("'" + dir + "' is in use by another tsrl process" +
                       (holder.empty() ? "" : " (" + holder + ")") +
                       "; wait for it to finish or choose another " + option);
    }
  } catch (...) {
    Release();
    throw;
  }
  RecordHolder(dir, command);
}

FolderLock FolderLock::Await(const std::string& path, const std::string& command) {
  FolderLock lock;
  lock.fd_ = Open(path);
  PollForLock(lock.fd_, path, [&] {
    return fmt::format("waiting for {} (held by {})", path, ReadHolder(lock.fd_));
  });
  lock.RecordHolder(path, command);
  return lock;
}

FolderLock FolderLock::AwaitDirectory(const std::string& dir) {
  EnsureDirectory(dir);
  FolderLock lock;
  lock.fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (lock.fd_ < 0)
    throw RuntimeError("cannot open the folder '" + dir + "' to lock it: " + std::strerror(errno));
  PollForLock(lock.fd_, dir, [&] { return "waiting for another tsrl process preparing " + dir; });
  return lock;
}

void FolderLock::RecordHolder(const std::string& what, const std::string& command) {
  const std::string previous = ReadHolder(fd_);
  if (!previous.empty())
    log::Debug("{}: taking over the lock of a run that has ended ({})", what, previous);
  char host[256] = "unknown";
  gethostname(host, sizeof host - 1);
  const std::string me = "pid " + std::to_string(::getpid()) + " on " + host + ", tsrl " + command +
                         ", since " + UtcNowIso() + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) < 0)
    log::Debug("{}: could not record the holder in the lock file", what);
}

FolderLock::~FolderLock() { Release(); }

FolderLock::FolderLock(FolderLock&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }

FolderLock& FolderLock::operator=(FolderLock&& other) noexcept {
  if (this != &other) {
    Release();
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

void FolderLock::Release() {
  if (fd_ < 0) return;
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
  fd_ = -1;
}

}  // namespace tsrl
