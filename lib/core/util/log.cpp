#include "core/util/log.h"

#include <spdlog/sinks/base_sink.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/dist_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <deque>
#include <exception>
#include <vector>

#include "core/util/error.h"

namespace tsrl::log {

namespace {

constexpr size_t kHeldLines = 20000;  // lines kept for a log file that is not open yet
constexpr const char* kFilePattern = "%Y-%m-%d %H:%M:%S.%e %-5l %v";

spdlog::level::level_enum ToSpd(Level l) { return static_cast<spdlog::level::level_enum>(l); }

// stderr: "<command>: [warning: ]message".
class ConsoleSink : public spdlog::sinks::base_sink<std::mutex> {
 public:
  void set_command(std::string c) {
    std::lock_guard<std::mutex> lock(mutex_);
    command_ = std::move(c);
  }

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    const char* prefix = "";
    switch (msg.level) {
      case spdlog::level::trace:
        prefix = "trace: ";
        break;
      case spdlog::level::debug:
        prefix = "debug: ";
        break;
      case spdlog::level::warn:
        prefix = "warning: ";
        break;
      case spdlog::level::err:
      case spdlog::level::critical:
        prefix = "error: ";
        break;
      default:
        break;
    }
    std::string line = command_.empty() ? std::string("tsrl: ") : "tsrl " + command_ + ": ";
    line += prefix;
    line.append(msg.payload.data(), msg.payload.size());
    line += '\n';
    std::fwrite(line.data(), 1, line.size(), stderr);
  }
  void flush_() override { std::fflush(stderr); }

 private:
  std::string command_;
};

// Formatted lines held until a log file opens.
class HoldSink : public spdlog::sinks::base_sink<std::mutex> {
 public:
  std::vector<std::string> Take() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::string> out(lines_.begin(), lines_.end());
    lines_.clear();
    return out;
  }
  void Clear() {
    std::lock_guard<std::mutex> lock(mutex_);
    lines_.clear();
  }

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    spdlog::memory_buf_t buf;
    formatter_->format(msg, buf);
    lines_.emplace_back(buf.data(), buf.size());
    if (lines_.size() > kHeldLines) lines_.pop_front();
  }
  void flush_() override {}

 private:
  std::deque<std::string> lines_;
};

struct State {
  std::shared_ptr<ConsoleSink> console = std::make_shared<ConsoleSink>();
  std::shared_ptr<HoldSink> hold = std::make_shared<HoldSink>();
  std::shared_ptr<spdlog::sinks::dist_sink_mt> files =
      std::make_shared<spdlog::sinks::dist_sink_mt>();
  std::shared_ptr<spdlog::logger> console_logger, file_logger;
  std::atomic<int> console_level{static_cast<int>(Level::kInfo)};
  std::atomic<int> open_files{0};
  std::mutex mutex;
  std::vector<std::shared_ptr<spdlog::sinks::sink>> parked;  // files of failed runs

  State() {
    console->set_level(spdlog::level::info);
    hold->set_pattern(kFilePattern);
    hold->set_level(spdlog::level::debug);
    files->set_level(spdlog::level::trace);
    files->add_sink(hold);
    // Two loggers so the file side can be written alone (WriteFileOnly).
    console_logger = std::make_shared<spdlog::logger>(
        "tsrl",
        spdlog::sinks_init_list{console, std::static_pointer_cast<spdlog::sinks::sink>(files)});
    console_logger->set_level(spdlog::level::trace);
    // Flushing at info hands log.txt to the kernel at every progress line, so a process
    // killed outright (SIGKILL, the OOM killer) keeps its log: before, the tail of a killed
    // run's log, minutes of it, stayed in stdio's buffer. Info lines come every few seconds
    // at most (progress lines are rate-limited), so this is one write() per few seconds.
    console_logger->flush_on(spdlog::level::info);
    file_logger = std::make_shared<spdlog::logger>("tsrl-file", files);
    file_logger->set_level(spdlog::level::trace);
    file_logger->flush_on(spdlog::level::info);
  }
};

State& S() {
  static State* state = new State;  // never destroyed: logging works during static teardown
  return *state;
}

// Whether the file exists and its last byte is not a newline.
bool EndsMidLine(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (!file) return false;
  const bool mid_line = std::fseek(file, -1, SEEK_END) == 0 && std::fgetc(file) != '\n';
  std::fclose(file);
  return mid_line;
}

}  // namespace

Level ParseLevel(std::string_view text) {
  static const std::pair<const char*, Level> kNames[] = {
      {"trace", Level::kTrace}, {"debug", Level::kDebug},  {"info", Level::kInfo},
      {"warn", Level::kWarn},   {"warning", Level::kWarn}, {"error", Level::kError},
      {"off", Level::kOff}};
  for (auto [name, level] : kNames)
    if (text == name) return level;
  throw UsageError("--log-level: '" + std::string(text) +
                   "' is not one of trace, debug, info, warn, error, off");
}

const char* LevelName(Level level) {
  switch (level) {
    case Level::kTrace:
      return "trace";
    case Level::kDebug:
      return "debug";
    case Level::kInfo:
      return "info";
    case Level::kWarn:
      return "warn";
    case Level::kError:
      return "error";
    case Level::kOff:
      return "off";
  }
  return "?";
}

void SetConsoleLevel(Level level) {
  State& s = S();
  s.console_level = static_cast<int>(level);
  s.console->set_level(ToSpd(level));
  // The log file is at least as detailed as the console: --log-level trace reaches it too.
  const Level file_level = level < Level::kDebug ? level : Level::kDebug;
  s.hold->set_level(ToSpd(file_level));
  std::lock_guard<std::mutex> lock(s.mutex);
  for (auto& sink : s.files->sinks()) sink->set_level(ToSpd(file_level));
}

Level ConsoleLevel() { return static_cast<Level>(S().console_level.load()); }

void SetCommand(std::string name) { S().console->set_command(std::move(name)); }

bool Enabled(Level level) {
  // The log file (or the lines held for it) takes debug and up, trace when the console does.
  return static_cast<int>(level) >=
         std::min(static_cast<int>(Level::kDebug), S().console_level.load());
}

void Write(Level level, std::string_view message) {
  S().console_logger->log(ToSpd(level), message);
}

void WriteFileOnly(Level level, std::string_view message) {
  S().file_logger->log(ToSpd(level), message);
}

struct FileLog::Impl {
  std::shared_ptr<spdlog::sinks::basic_file_sink_mt> sink;
};

FileLog::FileLog(const std::string& path, bool append)
    : impl_(std::make_shared<Impl>()), uncaught_at_start_(std::uncaught_exceptions()) {
  State& s = S();
  CloseFiles();  // a failed run's file, kept open for its error, ends here
  // What was logged before the folder opened belongs to this run: those lines are already
  // formatted, so they go into the file as they are, before spdlog appends to it.
  const bool cut_off = append && EndsMidLine(path);
  std::FILE* file = std::fopen(path.c_str(), append ? "ab" : "wb");
  if (!file) throw RuntimeError("cannot open the log file '" + path + "'");
  if (cut_off) std::fputc('\n', file);  // a killed run's last line, cut off by the kill
  for (const auto& line : s.hold->Take()) std::fwrite(line.data(), 1, line.size(), file);
  if (std::fclose(file) != 0) throw RuntimeError("cannot write the log file '" + path + "'");
  try {
    impl_->sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(path, /*truncate=*/false);
  } catch (const spdlog::spdlog_ex& e) {
    throw RuntimeError("cannot open the log file '" + path + "': " + e.what());
  }
  impl_->sink->set_pattern(kFilePattern);
  const Level console = ConsoleLevel();
  impl_->sink->set_level(ToSpd(console < Level::kDebug ? console : Level::kDebug));
  s.files->remove_sink(s.hold);
  s.files->add_sink(impl_->sink);
  ++s.open_files;
}

FileLog::~FileLog() {
  State& s = S();
  impl_->sink->flush();
  if (std::uncaught_exceptions() > uncaught_at_start_) {
    std::lock_guard<std::mutex> lock(s.mutex);
    s.parked.push_back(impl_->sink);  // stays attached until CloseFiles()
    return;
  }
  s.files->remove_sink(impl_->sink);
  if (--s.open_files == 0) {
    s.hold->Clear();
    s.files->add_sink(s.hold);
  }
}

void CloseFiles() {
  State& s = S();
  std::vector<std::shared_ptr<spdlog::sinks::sink>> parked;
  {
    std::lock_guard<std::mutex> lock(s.mutex);
    parked.swap(s.parked);
  }
  for (auto& sink : parked) {
    sink->flush();
    s.files->remove_sink(sink);
    if (--s.open_files == 0) {
      s.hold->Clear();
      s.files->add_sink(s.hold);
    }
  }
}

}  // namespace tsrl::log
