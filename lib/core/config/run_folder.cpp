#include "core/config/run_folder.h"

#include <dlfcn.h>
#include <unistd.h>

#include <ctime>
#include <exception>
#include <filesystem>
#include <mutex>

#include "core/util/atomic_file.h"
#include "core/util/build_info.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

std::map<std::string, std::string>& Facts() {
  static std::map<std::string, std::string> facts;
  return facts;
}
std::mutex g_facts_mutex;

std::string YamlString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

std::string YamlList(const std::vector<std::string>& items) {
  std::vector<std::string> quoted;
  for (const auto& s : items) quoted.push_back(YamlString(s));
  return "[" + Join(quoted, ", ") + "]";
}

}  // namespace

void SetManifestFact(const std::string& key, const std::string& value) {
  std::lock_guard<std::mutex> lock(g_facts_mutex);
  Facts()[key] = value;
}

std::string DescribeBlas() {
  using ConfigFn = char* (*)();
  if (auto fn = reinterpret_cast<ConfigFn>(dlsym(RTLD_DEFAULT, "openblas_get_config"))) {
    std::string text = fn();
    using ThreadsFn = int (*)();
    if (auto threads = reinterpret_cast<ThreadsFn>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads")))
      text += " (threads " + std::to_string(threads()) + ")";
    return text;
  }
  std::error_code ec;
  auto target = std::filesystem::canonical("/usr/lib/x86_64-linux-gnu/libblas.so.3", ec);
  if (!ec) return "not loaded by this binary; libblas.so.3 -> " + target.string();
  return "not loaded by this binary";
}

std::string UtcNowIso() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string CommandLine(const std::vector<std::string>& argv) {
  std::vector<std::string> quoted;
  for (const auto& a : argv) quoted.push_back(ShellQuote(a));
  return Join(quoted, " ");
}

RunFolder::RunFolder(std::string dir, const Config& config, RunInfo info, std::string prefix)
    : dir_(std::move(dir)),
      prefix_(std::move(prefix)),
      info_(std::move(info)),
      started_(UtcNowIso()) {
  EnsureDirectory(dir_);
  WriteFileAtomically(Path("config.yaml"), "# resolved by tsrl " + info_.command + " at " +
                                               started_ + "\n" + ConfigToYaml(config));
  WriteFileAtomically(Path("overrides.txt"), CommandLine(info_.argv) + "\n");
  WriteManifest("running", {});
  uncaught_at_start_ = std::uncaught_exceptions();
}

RunFolder::~RunFolder() {
  if (completed_ || std::uncaught_exceptions() <= uncaught_at_start_) return;
  try {
    WriteManifest("failed", {});
  } catch (...) {
    // Already unwinding from the real error; it is the one to report.
  }
}

std::string RunFolder::Path(const std::string& name) const {
  if (name == "config.yaml" || name == "overrides.txt" || name == "manifest.yaml")
    return JoinPath(dir_, prefix_ + name);
  return JoinPath(dir_, name);
}

void RunFolder::Complete(const std::map<std::string, std::string>& extra) {
  WriteManifest("complete", extra);
  completed_ = true;
}

void RunFolder::WriteManifest(const std::string& status,
                              const std::map<std::string, std::string>& extra) {
  char host[256] = "unknown";
  gethostname(host, sizeof host - 1);
  std::string m;
  m += "command: " + info_.command + "\n";
  m += "status: " + status + "\n";
  m += "tsrl_version: " + std::string(TsrlVersion()) + "\n";
  m += "git_commit: " + std::string(GitCommit()) + "\n";
  m += "build_type: " + std::string(BuildType()) + "\n";
  m += "started: " + started_ + "\n";
  if (status != "running") m += "finished: " + UtcNowIso() + "\n";
  m += "host: " + YamlString(host) + "\n";
  m += "threads: " + std::to_string(info_.threads) + "\n";
  m += "seeds:\n";
  for (const auto& [k, v] : info_.seeds) m += "  " + k + ": " + v + "\n";
  if (info_.seeds.empty()) m.replace(m.size() - 1, 1, " {}\n");
  m += "blas: " + YamlString(DescribeBlas()) + "\n";
  {
    std::lock_guard<std::mutex> lock(g_facts_mutex);
    if (!Facts().count("libtorch")) m += "libtorch: \"not linked\"\n";
    for (const auto& [k, v] : Facts()) m += k + ": " + YamlString(v) + "\n";
  }
  m += "config_files: " + YamlList(info_.config_files) + "\n";
  m += "overrides: " + YamlList(info_.overrides) + "\n";
  m += "command_line: " + YamlString(CommandLine(info_.argv)) + "\n";
  for (const auto& [k, v] : extra) m += k + ": " + YamlString(v) + "\n";
  WriteFileAtomically(Path("manifest.yaml"), m);
}

}  // namespace tsrl
