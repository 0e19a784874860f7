#pragma once
// One writer per folder (docs/running.md §2): an exclusive lock on DIR/.lock, held from the
// start of a run to its end. A second tsrl writing into the same folder stops with exit code 2
// and names the process that holds it. The lock is the kernel's (flock), so it is released when
// its process ends in any way; a .lock file left by a killed run is simply taken over.

#include <string>

namespace tsrl {

class FolderLock {
 public:
  FolderLock() = default;
  // Creates `dir` if needed and takes its lock; throws UsageError when another process holds it.
  // `command` is what the holder is doing, for the message the next one gets.
  FolderLock(const std::string& dir, const std::string& command);
  ~FolderLock();
  FolderLock(FolderLock&& other) noexcept;
  FolderLock& operator=(FolderLock&& other) noexcept;
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

  bool held() const { return fd_ >= 0; }
  void Release();

 private:
  int fd_ = -1;
};

}  // namespace tsrl
