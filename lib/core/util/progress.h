#pragma once
// Progress of long work on stderr: a redrawn bar on a terminal, otherwise one line every few
// seconds (Slurm logs stay readable); the run folder's log.txt gets a line every 5 s either way.
// Safe to advance from several worker threads.

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

namespace tsrl {

// Seconds left when `done` of `total` units are done, `elapsed` seconds after starting from
// `resumed_at` (0 for a fresh start), at the rate since then; negative when it cannot be told.
double SecondsLeft(double elapsed, int64_t done, int64_t total, int64_t resumed_at);

class Progress {
 public:
  // `total` units of work; 0 means unknown (counts only).
  Progress(std::string label, int64_t total, std::string unit = "");
  ~Progress();

  void Advance(int64_t n = 1);
  void Set(int64_t done);
  // Starts from `done` units already done (a resumed run): the rate and the time left count
  // only the work done since.
  void Resume(int64_t done);
  // Extra text shown after the counts, such as the latest episode return.
  void SetNote(std::string note);
  // Prints the final line (idempotent).
  void Finish();

  // Disables all output (tests); the environment variable TSRL_QUIET=1 does the same.
  static void SetQuiet(bool quiet);

 private:
  void MaybeDraw(bool force);

  std::string label_, unit_;
  int64_t total_;
  std::atomic<int64_t> done_{0};
  int64_t resumed_at_ = 0;
  std::mutex mutex_;
  std::string note_;
  std::chrono::steady_clock::time_point start_, last_draw_, last_file_line_;
  bool tty_;
  bool finished_ = false;
  bool drew_ = false;
};

}  // namespace tsrl
