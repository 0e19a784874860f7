#include "core/util/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

#include "core/util/log.h"

namespace tsrl {

namespace {

std::atomic<bool> g_quiet{false};

bool QuietFromEnv() {
  const char* v = std::getenv("TSRL_QUIET");
  return v && *v && *v != '0';
}

std::string FormatSeconds(double s) {
  if (s < 60) return fmt::format("{:.0f}s", s);
  if (s < 3600) return fmt::format("{}m{:02d}s", int(s) / 60, int(s) % 60);
  return fmt::format("{}h{:02d}m", int(s) / 3600, (int(s) / 60) % 60);
}

}  // namespace

void Progress::SetQuiet(bool quiet) { g_quiet = quiet; }

Progress::Progress(std::string label, int64_t total, std::string unit)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_),
      last_file_line_(start_),
      tty_(::isatty(STDERR_FILENO)) {}

Progress::~Progress() { Finish(); }

void Progress::Advance(int64_t n) {
  done_ += n;
  MaybeDraw(false);
}

void Progress::Set(int64_t done) {
  done_ = done;
  MaybeDraw(false);
}

void Progress::Resume(int64_t done) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    resumed_at_ = done;
  }
  Set(done);
}

double SecondsLeft(double elapsed, int64_t done, int64_t total, int64_t resumed_at) {
  if (done <= resumed_at || done >= total) return -1;
  return elapsed * double(total - done) / double(done - resumed_at);
}

void Progress::SetNote(std::string note) {
  std::lock_guard<std::mutex> lock(mutex_);
  note_ = std::move(note);
}

void Progress::Finish() {
  MaybeDraw(true);
  std::lock_guard<std::mutex> lock(mutex_);
  finished_ = true;
}

void Progress::MaybeDraw(bool force) {
  const bool console = !(g_quiet || QuietFromEnv());
  auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  double since = std::chrono::duration<double>(now - last_draw_).count();
  double since_file = std::chrono::duration<double>(now - last_file_line_).count();
  const bool draw = console && (force || since >= (tty_ ? 0.2 : 5.0));
  const bool file_line = force || since_file >= 5.0;  // the run's log.txt: every 5 s
  if (!draw && !file_line) return;
  if (force && !drew_ && std::chrono::duration<double>(now - start_).count() < 0.5)
    return;  // short work: no noise in logs
  if (draw) {
    last_draw_ = now;
    drew_ = true;
  }
  int64_t done = done_;
  double elapsed = std::chrono::duration<double>(now - start_).count();
  std::string line;
  if (total_ > 0) {
    double frac = std::min(1.0, double(done) / double(total_));
    const double left = SecondsLeft(elapsed, done, total_, resumed_at_);
    std::string eta = left >= 0 ? " eta " + FormatSeconds(left) : "";
    if (tty_) {
      int width = 24, filled = int(frac * width);
      std::string bar = std::string(filled, '#') + std::string(width - filled, '.');
      line = fmt::format("[{}] {:>3.0f}% {}/{}{}{} {}{}", bar, 100 * frac, done, total_,
                         unit_.empty() ? "" : " ", unit_, FormatSeconds(elapsed), eta);
    } else {
      line = fmt::format("{:>3.0f}% {}/{}{}{} {}{}", 100 * frac, done, total_,
                         unit_.empty() ? "" : " ", unit_, FormatSeconds(elapsed), eta);
    }
  } else {
    line = fmt::format("{}{}{} {}", done, unit_.empty() ? "" : " ", unit_, FormatSeconds(elapsed));
  }
  std::string text = label_ + " " + line + (note_.empty() ? "" : "  " + note_);
  if (file_line) {
    last_file_line_ = now;
    log::WriteFileOnly(log::Level::kInfo, text);
  }
  if (!draw) return;
  if (tty_) {
    std::fprintf(stderr, "\r\033[K%s%s", text.c_str(), force ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s\n", text.c_str());
  }
  std::fflush(stderr);
}

}  // namespace tsrl
