#pragma once
// Helpers shared by the test binaries: temporary folders, the shared real-data folder, fixture
// files, and running the built `tsrl` binary.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace tsrl::testing {

// A fresh folder under /tmp, removed (with its contents) on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// ../shared/data relative to the source tree, or "" when it is absent (tests then GTEST_SKIP).
std::string SharedDataDir();
std::string SourceDir();
std::string FixturePath(const std::string& name);  // tests/fixtures/<name>

void WriteText(const std::string& path, const std::string& text);
std::string ReadText(const std::string& path);
std::vector<std::vector<std::string>> ReadCsvRows(const std::string& path);  // header included

// Writes a synthetic city folder (orders + synthetic wind) for `days` days starting at the
// preset's start date, quietly. `preset` is an embedded preset name.
void MakeSyntheticCity(const std::string& dir, int days, const std::string& preset = "hangzhou",
                       std::vector<std::string> sets = {});

// A model folder of `method` (a learned method's name, or "low" for the velocity controller)
// with freshly initialised weights, exported by `tsrl init-model` once per build of tsrl into
// build/test-models/ and shared by the tests, which never write weight names of their own.
// Empty when this tsrl has no libtorch (the caller skips).
std::string UntrainedModel(const std::string& method);
// That folder's files copied into `dir` (created); false when there is none.
bool CopyUntrainedModel(const std::string& method, const std::string& dir);

struct CommandResult {
  int exit_code = -1;
  std::string out, err;
};
// Runs build/tsrl with `args` (each shell-quoted), capturing stdout and stderr.
CommandResult RunTsrl(const std::vector<std::string>& args);
// The same with extra environment variables ("NAME=value"), e.g. TSRL_FAULT_INJECT=...
CommandResult RunTsrlWithEnv(const std::vector<std::string>& env,
                             const std::vector<std::string>& args);

// build/tsrl running in the background, for the tests that signal it (job control). Killed
// (SIGKILL) on destruction if it is still running, so a failing test leaves no process behind.
class BackgroundTsrl {
 public:
  explicit BackgroundTsrl(const std::vector<std::string>& args,
                          const std::vector<std::string>& env = {});
  ~BackgroundTsrl();
  BackgroundTsrl(const BackgroundTsrl&) = delete;
  BackgroundTsrl& operator=(const BackgroundTsrl&) = delete;
  int pid() const { return pid_; }
  void Signal(int signal);
  // Waits for the exit; the code is 128 + the signal when a signal ended it.
  CommandResult Wait();

 private:
  TempDir dir_;
  int pid_ = -1;
  bool reaped_ = false;
  int status_ = 0;
};

// Waits up to `seconds` for `predicate`; returns whether it held.
bool WaitFor(double seconds, const std::function<bool()>& predicate);

}  // namespace tsrl::testing
