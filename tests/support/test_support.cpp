#include "support/test_support.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "core/config/config.h"
#include "core/data/preprocess.h"
#include "core/sim/observation.h"
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/progress.h"
#include "core/util/rng.h"
#include "core/util/strings.h"
#include "core/weather/fetch.h"

namespace tsrl::testing {

TempDir::TempDir() {
  char tmpl[] = "/tmp/tsrl_test_XXXXXX";
  char* p = mkdtemp(tmpl);
  if (!p) std::abort();
  path_ = p;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string SourceDir() { return TSRL_SOURCE_DIR; }

std::string SharedDataDir() {
  std::string dir = SourceDir() + "/../shared/data";
  return std::filesystem::is_directory(dir) ? dir : "";
}

std::string FixturePath(const std::string& name) { return SourceDir() + "/tests/fixtures/" + name; }

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::vector<std::string>> ReadCsvRows(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  CsvReader csv(path);
  while (csv.Next()) {
    std::vector<std::string> row;
    for (auto f : csv.fields()) row.emplace_back(f);
    rows.push_back(std::move(row));
  }
  return rows;
}

void MakeSyntheticCity(const std::string& dir, int days, const std::string& preset,
                       std::vector<std::string> sets) {
  Progress::SetQuiet(true);
  Config base = LoadConfig({preset}, {});
  sets.push_back("city.end_date=" + FormatIsoDate(base.city.start_date + (days - 1)));
  PreprocessOptions pre;
  pre.synthetic = true;
  pre.out_dir = dir;
  pre.config = LoadConfig({preset}, sets);
  pre.run.command = "preprocess";
  RunPreprocess(pre);
  FetchWeatherOptions weather;
  weather.synthetic = true;
  weather.out_dir = dir;
  weather.config = LoadConfigOver(dir + "/config.yaml", {}, {});
  weather.run.command = "fetch-weather";
  RunFetchWeather(weather);
}

std::string UntrainedModel(const std::string& method) {
  namespace fs = std::filesystem;
  const fs::path binary = fs::path(TSRL_BINARY_DIR) / "tsrl";
  std::error_code ec;
  // Keyed by the binary's build time, so a rebuilt network is never flown from a stale folder.
  const auto built = fs::last_write_time(binary, ec).time_since_epoch().count();
  if (ec) return "";
  const fs::path cache = fs::path(TSRL_BINARY_DIR) / "test-models" / std::to_string(built);
  const fs::path dir = cache / method;
  if (fs::exists(dir / "manifest.yaml")) return dir.string();
  fs::create_directories(cache);
  // Several test processes may want it at once: each writes its own, the first rename wins.
  const std::string scratch = (cache / (method + ".XXXXXX")).string();
  std::vector<char> name(scratch.begin(), scratch.end());
  name.push_back('\0');
  if (!mkdtemp(name.data())) return "";
  const std::string tmp = name.data();
  CommandResult r = RunTsrl({"init-model", "--method", method, "--out", tmp + "/model"});
  if (r.exit_code != 0) {
    fs::remove_all(tmp, ec);
    if (r.err.find("unknown subcommand") != std::string::npos) return "";  // built without torch
    ADD_FAILURE() << "tsrl init-model --method " << method << ": " << r.err;
    return "";
  }
  fs::rename(tmp + "/model", dir, ec);
  fs::remove_all(tmp, ec);
  return fs::exists(dir / "manifest.yaml") ? dir.string() : "";
}

bool CopyUntrainedModel(const std::string& method, const std::string& dir) {
  const std::string from = UntrainedModel(method);
  if (from.empty()) return false;
  std::filesystem::create_directories(dir);
  std::filesystem::copy(
      from, dir,
      std::filesystem::copy_options::recursive | std::filesystem::copy_options::overwrite_existing);
  return true;
}

CommandResult RunTsrl(const std::vector<std::string>& args) { return RunTsrlWithEnv({}, args); }

CommandResult RunTsrlWithEnv(const std::vector<std::string>& env,
                             const std::vector<std::string>& args) {
  BackgroundTsrl process(args, env);
  return process.Wait();
}

BackgroundTsrl::BackgroundTsrl(const std::vector<std::string>& args,
                               const std::vector<std::string>& env) {
  const std::string binary = std::string(TSRL_BINARY_DIR) + "/tsrl";
  const std::string out = dir_.File("out"), err = dir_.File("err");
  std::vector<std::string> argv = {binary};
  argv.insert(argv.end(), args.begin(), args.end());
  pid_ = fork();
  if (pid_ == 0) {
    int out_fd = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    int err_fd = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(out_fd, STDOUT_FILENO);
    dup2(err_fd, STDERR_FILENO);
    setenv("TSRL_QUIET", "1", 1);
    for (const auto& e : env) putenv(strdup(e.c_str()));
    std::vector<char*> raw;
    for (auto& a : argv) raw.push_back(a.data());
    raw.push_back(nullptr);
    execv(binary.c_str(), raw.data());
    _exit(127);
  }
}

BackgroundTsrl::~BackgroundTsrl() {
  if (pid_ > 0 && !reaped_) {
    kill(pid_, SIGKILL);
    waitpid(pid_, &status_, 0);
  }
}

void BackgroundTsrl::Signal(int signal) { kill(pid_, signal); }

CommandResult BackgroundTsrl::Wait() {
  if (!reaped_) {
    waitpid(pid_, &status_, 0);
    reaped_ = true;
  }
  CommandResult r;
  r.exit_code = WIFEXITED(status_) ? WEXITSTATUS(status_) : 128 + WTERMSIG(status_);
  r.out = ReadText(dir_.File("out"));
  r.err = ReadText(dir_.File("err"));
  return r;
}

bool WaitFor(double seconds, const std::function<bool()>& predicate) {
  auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    if (predicate()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return predicate();
}

}  // namespace tsrl::testing
