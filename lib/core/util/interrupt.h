#pragma once
// SIGINT, SIGTERM and SIGHUP end a run cleanly (docs/running.md §4): the first signal only raises
// a flag that long loops poll with CheckInterrupt(), which throws Interrupted at a point where
// nothing is half-written; the run folder then says `status: interrupted` and tsrl exits 130
// (SIGINT), 143 (SIGTERM) or 129 (SIGHUP: a closed terminal, or a runner such as paper.sh passing
// on its own). A second signal ends the process at once.

#include <stdexcept>
#include <string>

namespace tsrl {

class Interrupted : public std::runtime_error {
 public:
  explicit Interrupted(int signal);
  int signal() const { return signal_; }
  int exit_code() const { return 128 + signal_; }

 private:
  int signal_;
};

void InstallInterruptHandlers();
// The signal received (SIGINT, SIGTERM or SIGHUP), or 0.
int InterruptSignal();
inline bool InterruptRequested() { return InterruptSignal() != 0; }
// Throws Interrupted when a signal has arrived.
void CheckInterrupt();
// As if `signal` had arrived; 0 clears it. For a host that takes the signals itself (the Python
// module: Ctrl-C in tsrl.evaluate) and for fault injection.
void RequestInterrupt(int signal);
inline void SetInterruptForTesting(int signal) { RequestInterrupt(signal); }
const char* SignalName(int signal);

// What the user can do after an interrupt ("resume with: ..."), set by the run that was
// interrupted and printed by main with the exit message.
void SetInterruptAdvice(std::string advice);
std::string InterruptAdvice();

}  // namespace tsrl
