#pragma once
// Output files are written under a temporary name and renamed into place, so a killed run
// never leaves a half-written table that looks complete.

#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>

namespace tsrl {

// Writes `content` to `path` atomically (temp file in the same folder, fsync, rename).
// Throws RuntimeError naming the path on failure.
void WriteFileAtomically(const std::string& path, std::string_view content);

// Streams a large file to a temporary name; Commit() renames it into place. If the object is
// destroyed without Commit() (an exception, a crash), the temporary file is removed.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(std::string path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  void Write(std::string_view data);
  void Commit();
  const std::string& path() const { return path_; }

 private:
  std::string path_, temp_path_;
  std::FILE* file_ = nullptr;
};

// Creates the folder and its parents; throws UsageError naming it if that is impossible.
void EnsureDirectory(const std::string& dir);
bool FileExists(const std::string& path);
// Reads a whole (small) file; throws UsageError naming it if it cannot be read.
std::string ReadFile(const std::string& path);

// The most a config file or a sweep spec may hold; real ones are a few kB.
inline constexpr size_t kMaxConfigFileBytes = size_t{4} << 20;
// Reads a file given by the user that must be small (a config, a sweep spec) without ever
// blocking or growing without bound: throws UsageError naming `what` and the path when it is
// not a regular file (a FIFO would wait for a writer, /dev/zero never ends) or holds more than
// `max_bytes`; otherwise the same errors as ReadFile.
std::string ReadSmallFile(const std::string& path, size_t max_bytes, const std::string& what);
// Throws UsageError when `path` is a directory where a file is expected (opening one for
// reading succeeds on Linux and reads nothing, which would pass for an empty file).
void RejectDirectory(const std::string& path);
std::string JoinPath(const std::string& dir, const std::string& name);
// `path` made absolute and normal, without a trailing slash ("" stays ""), so two spellings of
// one folder compare equal.
std::string AbsolutePath(const std::string& path);

}  // namespace tsrl
