#include "core/util/atomic_file.h"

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

std::string JoinPath(const std::string& dir, const std::string& name) {
  if (dir.empty()) return name;
  return (std::filesystem::path(dir) / name).string();
}

}  // namespace tsrl
