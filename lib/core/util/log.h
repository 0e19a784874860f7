#pragma once
// Diagnostics (spdlog underneath; docs/running.md §3).
//
//   log::Info("reading {} ({} rows)", path, rows);
//   log::Warn("{} UAVs stranded", n);
//
// Two destinations: stderr gets the short lines at the console level (info unless --log-level,
// -v or -q say otherwise), prefixed with the subcommand ("eval: ..."); the open run folder's
// log.txt gets everything at debug level or finer, with timestamps, including what was logged
// before the folder was opened. Results never go through here: they go to files and stdout.

#include <fmt/core.h>

#include <memory>
#include <string>
#include <string_view>

namespace tsrl::log {

enum class Level { kTrace = 0, kDebug = 1, kInfo = 2, kWarn = 3, kError = 4, kOff = 5 };

// Parses trace|debug|info|warn|error|off; throws UsageError otherwise.
Level ParseLevel(std::string_view text);
const char* LevelName(Level level);

void SetConsoleLevel(Level level);
Level ConsoleLevel();
// The subcommand, shown before every stderr line.
void SetCommand(std::string name);

// Whether a message at `level` goes anywhere (use before building expensive messages).
bool Enabled(Level level);
void Write(Level level, std::string_view message);
// Only to the run folder's log (e.g. progress lines, which stderr draws itself).
void WriteFileOnly(Level level, std::string_view message);

template <class... Args>
void Trace(fmt::format_string<Args...> f, Args&&... args) {
  if (Enabled(Level::kTrace)) Write(Level::kTrace, fmt::format(f, std::forward<Args>(args)...));
}
template <class... Args>
void Debug(fmt::format_string<Args...> f, Args&&... args) {
  if (Enabled(Level::kDebug)) Write(Level::kDebug, fmt::format(f, std::forward<Args>(args)...));
}
template <class... Args>
void Info(fmt::format_string<Args...> f, Args&&... args) {
  if (Enabled(Level::kInfo)) Write(Level::kInfo, fmt::format(f, std::forward<Args>(args)...));
}
template <class... Args>
void Warn(fmt::format_string<Args...> f, Args&&... args) {
  if (Enabled(Level::kWarn)) Write(Level::kWarn, fmt::format(f, std::forward<Args>(args)...));
}
template <class... Args>
void Error(fmt::format_string<Args...> f, Args&&... args) {
  if (Enabled(Level::kError)) Write(Level::kError, fmt::format(f, std::forward<Args>(args)...));
}

// A run folder's log file, fed from construction on (after the messages held since the process
// started or since the previous file closed). When it is destroyed by an exception it stays open
// until CloseFiles(), so the error the command ends with is written into it too.
class FileLog {
 public:
  FileLog(const std::string& path, bool append);
  ~FileLog();
  FileLog(const FileLog&) = delete;
  FileLog& operator=(const FileLog&) = delete;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
  int uncaught_at_start_ = 0;
};
// Closes the files kept open for a failed run (main, after printing the error).
void CloseFiles();

}  // namespace tsrl::log
