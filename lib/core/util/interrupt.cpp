#include "core/util/interrupt.h"

#include <atomic>
#include <csignal>

namespace tsrl {

namespace {

std::atomic<int> g_signal{0};
std::string g_advice = "nothing was left half-written";

extern "C" void OnSignal(int signal) {
  g_signal.store(signal, std::memory_order_relaxed);
  std::signal(signal, SIG_DFL);  // a second one ends the process
}

}  // namespace

Interrupted::Interrupted(int signal)
    : std::runtime_error(std::string("interrupted by ") + SignalName(signal)), signal_(signal) {}

void InstallInterruptHandlers() {
  struct sigaction action = {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int InterruptSignal() { return g_signal.load(std::memory_order_relaxed); }

void CheckInterrupt() {
  if (int s = InterruptSignal()) throw Interrupted(s);
}

void SetInterruptForTesting(int signal) { g_signal.store(signal); }

void SetInterruptAdvice(std::string advice) { g_advice = std::move(advice); }
std::string InterruptAdvice() { return g_advice; }

const char* SignalName(int signal) {
  switch (signal) {
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    default:
      return "a signal";
  }
}

}  // namespace tsrl
