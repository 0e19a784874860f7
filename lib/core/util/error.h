#pragma once
// The two failure kinds a command can end with. `tsrl` maps them to exit codes.

#include <stdexcept>
#include <string>

namespace tsrl {

// Bad usage or bad input (exit code 2). The message names the file, line or key at fault.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A failure while doing the work, such as a network error or a full disk (exit code 1).
class RuntimeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace tsrl
