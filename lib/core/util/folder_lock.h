#pragma once
// Exclusive locks on a lock file (the kernel's flock, so a lock is released when its process
// ends in any way; a lock file left by a killed run is simply taken over). The holder writes
// who it is into the file, for the message the next one gets.
//
// - One writer per folder (docs/running.md §2): DIR/.lock, held from the start of a run to its
//   end. A second tsrl writing into the same folder stops with exit code 2 and names the
//   process that holds it.
// - A waiting lock (FolderLock::Await): a sweep cell that needs a shared stage waits until the
//   cell making it is done (docs/running.md §10.3), and stays interruptible meanwhile.

#include <string>

namespace tsrl {

class FolderLock {
 public:
  FolderLock() = default;
  // Creates `dir` if needed and takes DIR/.lock; throws UsageError when another process holds
  // it, asking for another `option` (what the user named `dir` with: --out, --trace, out=).
  // `command` is what the holder is doing, for the message the next one gets.
  FolderLock(const std::string& dir, const std::string& command,
             const std::string& option = "--out");
  // Waits until this process holds the lock file `path` (created if needed). Polls, so a
  // SIGINT, SIGTERM or SIGHUP is seen within 0.1 s (CheckInterrupt throws Interrupted). Logs
  // once, naming the holder, when it has to wait.
  static FolderLock Await(const std::string& path, const std::string& command);
  // Waits, as Await does, for a lock on the directory `dir` itself (created if needed): a turn
  // that puts no file into the folder, for the processes that may be making a new folder their
  // own at once (PrepareSweepFolder); the holder is not recorded.
  static FolderLock AwaitDirectory(const std::string& dir);
  ~FolderLock();
  FolderLock(FolderLock&& other) noexcept;
  FolderLock& operator=(FolderLock&& other) noexcept;
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

  bool held() const { return fd_ >= 0; }
  void Release();

 private:
  static int Open(const std::string& path);
  void RecordHolder(const std::string& what, const std::string& command);

  int fd_ = -1;
};

}  // namespace tsrl
