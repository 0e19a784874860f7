#include "core/util/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/util/error.h"
#include "core/util/fault.h"

namespace tsrl {

namespace {

std::string TempName(const std::string& path) {
  static std::atomic<int> counter{0};
  return path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
}

[[noreturn]] void Fail(const std::string& what, const std::string& path) {
  throw RuntimeError(what + " '" + path + "': " + std::strerror(errno));
}

}  // namespace

AtomicFileWriter::AtomicFileWriter(std::string path)
    : path_(std::move(path)), temp_path_(TempName(path_)) {
  file_ = std::fopen(temp_path_.c_str(), "wb");
  if (!file_) Fail("cannot create", temp_path_);
}

AtomicFileWriter::~AtomicFileWriter() {
  if (file_) {
    std::fclose(file_);
    std::remove(temp_path_.c_str());
  }
}

// A full disk on demand (TSRL_FAULT_INJECT=write-fail:SUBSTRING), for the tests of the paths
// that handle one.
static bool WriteFaultInjected(const std::string& path) {
  static const std::optional<std::string> pattern = InjectedFault("write-fail");
  return pattern && path.find(*pattern) != std::string::npos;
}

void AtomicFileWriter::Write(std::string_view data) {
  if (!file_) throw RuntimeError("write after commit to '" + path_ + "'");
  if (WriteFaultInjected(path_)) {
    errno = ENOSPC;
    Fail("cannot write", temp_path_);
  }
  if (std::fwrite(data.data(), 1, data.size(), file_) != data.size())
    Fail("cannot write", temp_path_);
}

void AtomicFileWriter::Commit() {
  if (!file_) return;
  if (std::fflush(file_) != 0 || ::fsync(fileno(file_)) != 0) Fail("cannot flush", temp_path_);
  if (std::fclose(file_) != 0) {
    file_ = nullptr;
    Fail("cannot close", temp_path_);
  }
  file_ = nullptr;
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) Fail("cannot rename into", path_);
}

void WriteFileAtomically(const std::string& path, std::string_view content) {
  AtomicFileWriter writer(path);
  writer.Write(content);
  writer.Commit();
}

void EnsureDirectory(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw UsageError("cannot create output folder '" + dir + "': " + ec.message());
}

bool FileExists(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(path, ec);
}

void RejectDirectory(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw UsageError("'" + path + "' is a directory, not a file");
}

std::string ReadFile(const std::string& path) {
  RejectDirectory(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError("cannot read '" + path + "': " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

namespace {

const char* FileKind(mode_t mode) {
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "a special file";
}

class FdCloser {
 public:
  explicit FdCloser(int fd) : fd_(fd) {}
  ~FdCloser() { ::close(fd_); }
  FdCloser(const FdCloser&) = delete;
  FdCloser& operator=(const FdCloser&) = delete;

 private:
  int fd_;
};

}  // namespace

std::string ReadSmallFile(const std::string& path, size_t max_bytes, const std::string& what) {
  RejectDirectory(path);
  // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw UsageError("cannot read '" + path + "': " + std::strerror(errno));
  FdCloser closer(fd);
  struct stat st;
  if (::fstat(fd, &st) != 0)
    throw UsageError("cannot read '" + path + "': " + std::strerror(errno));
  const std::string named = what + " '" + path + "'";
  if (!S_ISREG(st.st_mode))
    throw UsageError(named + " is " + FileKind(st.st_mode) + ", not a regular file");
  auto too_large = [&](const std::string& size) {
    return UsageError(named + " is " + size + " bytes, more than the limit of " +
                      std::to_string(max_bytes) + " bytes");
  };
  if (static_cast<uintmax_t>(st.st_size) > max_bytes) throw too_large(std::to_string(st.st_size));
  std::string content;
  char chunk[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw UsageError("cannot read '" + path + "': " + std::strerror(errno));
    if (n == 0) return content;
    content.append(chunk, static_cast<size_t>(n));
    // A file that grows while it is read is refused too.
    if (content.size() > max_bytes) throw too_large("more than " + std::to_string(max_bytes));
  }
}

std::string AbsolutePath(const std::string& path) {
  if (path.empty()) return path;
  std::string normal = std::filesystem::absolute(path).lexically_normal().string();
  while (normal.size() > 1 && normal.back() == '/') normal.pop_back();
  return normal;
}

std::string JoinPath(const std::string& dir, const std::string& name) {
  if (dir.empty()) return name;
  return (std::filesystem::path(dir) / name).string();
}

}  // namespace tsrl
