#include "core/util/interrupt.h"

#include <time.h>

#include <atomic>
#include <csignal>
#include <cstdint>

namespace tsrl {

namespace {

std::atomic<int> g_signal{0};
std::atomic<int64_t> g_first_ns{0};  // when the first signal came (CLOCK_MONOTONIC)
std::string g_advice = "nothing was left half-written";

// One interrupt can arrive twice at once: Slurm's scancel signals every process of a job step,
// and a sweep cell forwards the signal to its stage too. A second signal within this window is
// the same interrupt; a later one ends the process.
constexpr int64_t kSameInterruptNs = 1'000'000'000;

// SIGHUP as SIGTERM: without a handler it would end the process at once, leaving its run folders
// `status: running`.
constexpr int kInterruptSignals[] = {SIGINT, SIGTERM, SIGHUP};

int64_t MonotonicNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);  // async-signal-safe
  return int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

extern "C" void OnSignal(int signal) {
  const int64_t now = MonotonicNs();
  if (g_signal.load(std::memory_order_relaxed) == 0) {
    g_first_ns.store(now, std::memory_order_relaxed);
    g_signal.store(signal, std::memory_order_relaxed);
    return;
  }
  if (now - g_first_ns.load(std::memory_order_relaxed) < kSameInterruptNs) return;
  std::signal(signal, SIG_DFL);  // a second interrupt ends the process at once
  std::raise(signal);
}

}  // namespace

Interrupted::Interrupted(int signal)
    : std::runtime_error(std::string("interrupted by ") + SignalName(signal)), signal_(signal) {}

void InstallInterruptHandlers() {
  struct sigaction action = {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  for (int signal : kInterruptSignals) sigaction(signal, &action, nullptr);
}

int InterruptSignal() { return g_signal.load(std::memory_order_relaxed); }

void CheckInterrupt() {
  if (int s = InterruptSignal()) throw Interrupted(s);
}

void RequestInterrupt(int signal) { g_signal.store(signal); }

void SetInterruptAdvice(std::string advice) { g_advice = std::move(advice); }
std::string InterruptAdvice() { return g_advice; }

const char* SignalName(int signal) {
  switch (signal) {
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    case SIGHUP:
      return "SIGHUP";
    default:
      return "a signal";
  }
}

}  // namespace tsrl
