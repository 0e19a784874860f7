#include "core/config/run_folder.h"

#include <dlfcn.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <exception>
#include <filesystem>
#include <mutex>

#include "core/util/atomic_file.h"
#include "core/util/build_info.h"
#include "core/util/civil_time.h"
#include "core/util/error.h"
#include "core/util/interrupt.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

std::map<std::string, std::string>& Facts() {
  static std::map<std::string, std::string> facts;
  return facts;
}
std::mutex g_facts_mutex;

// The manifest's free-text values are double-quoted, so that ManifestValue can read every
// top-level value from its line.
void EmitQuoted(YAML::Emitter& m, const std::string& key, const std::string& value) {
  m << YAML::Key << key << YAML::Value << YAML::DoubleQuoted << value;
}

void EmitQuotedList(YAML::Emitter& m, const std::string& key,
                    const std::vector<std::string>& items) {
  m << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& item : items) m << YAML::DoubleQuoted << item;
  m << YAML::EndSeq;
}

}  // namespace

void SetManifestFact(const std::string& key, const std::string& value) {
  std::lock_guard<std::mutex> lock(g_facts_mutex);
  Facts()[key] = value;
}

void SetBlasThreads(int threads) {
  using SetThreadsFn = void (*)(int);
  if (auto fn = reinterpret_cast<SetThreadsFn>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
    fn(threads);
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

std::string CommandLine(const std::vector<std::string>& argv) {
  std::vector<std::string> quoted;
  for (const auto& a : argv) quoted.push_back(ShellQuote(a));
  return Join(quoted, " ");
}

namespace {

constexpr const char* kStaging = ".staging";
constexpr const char* kLastFailed = "last-failed-run";

bool IsProvenance(const std::string& name) {
  return name == "config.yaml" || name == "overrides.txt" || name == "manifest.yaml" ||
         name == "log.txt";
}

void RemoveAll(const std::string& path) {
  std::error_code ec;
  std::filesystem::remove_all(path, ec);
  if (ec) throw RuntimeError("cannot remove '" + path + "': " + ec.message());
}

// What tsrl itself leaves in a folder besides a run's outputs: the lock, and a staging area or
// a failed run's leftovers that are tsrl's (empty, or holding the run's manifest). Anything
// else of those names is the user's, which tsrl neither counts as its own nor removes.
bool IsHousekeeping(const std::string& dir, const std::string& name, const std::string& prefix) {
  if (name == ".lock") return true;
  if (name != kStaging && name != kLastFailed) return false;
  const std::string path = JoinPath(dir, name);
  std::error_code ec;
  return std::filesystem::is_directory(path, ec) &&
         (std::filesystem::is_empty(path, ec) ||
          FileExists(JoinPath(path, prefix + "manifest.yaml")));
}

}  // namespace

void RequireOwnFolder(const std::string& dir, const std::string& command,
                      const RunFolderOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return;
  const std::string own = ManifestValue(dir, options.prefix, "command");
  if (!own.empty()) {
    if (own == command ||
        std::find(options.same_as.begin(), options.same_as.end(), own) != options.same_as.end())
      return;
    throw UsageError("'" + dir + "' holds the output of `tsrl " + own + "` (" + options.prefix +
                     "manifest.yaml): " + command + " does not write into another command's " +
                     "folder; choose another " + options.out_option);
  }
  if (!options.prefix.empty()) {
    const std::string host = ManifestValue(dir, "", "command");
    if (!host.empty() &&
        std::find(options.joins.begin(), options.joins.end(), host) != options.joins.end())
      return;
    if (!host.empty())
      throw UsageError("'" + dir + "' holds the output of `tsrl " + host + "`: " + command +
                       " writes only into " + Join(options.joins, ", ") + " folders");
  }
  auto expected = [&](const std::string& name) {
    return std::any_of(options.expected.begin(), options.expected.end(), [&](const auto& e) {
      return e.ends_with("*") ? name.starts_with(e.substr(0, e.size() - 1)) : name == e;
    });
  };
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec))
    if (const std::string name = entry.path().filename().string();
        !IsHousekeeping(dir, name, options.prefix) && !expected(name))
      throw UsageError("'" + dir + "' is not empty and holds no tsrl " + command + " run (no " +
                       options.prefix + "manifest.yaml): tsrl writes only into a new or empty " +
                       "folder or one of its own runs; choose another " + options.out_option);
  if (ec) throw UsageError("cannot read '" + dir + "': " + ec.message());
}

RunFolder::RunFolder(std::string dir, const Config& config, RunInfo info, RunFolderOptions options,
                     FolderLock lock)
    : dir_(std::move(dir)),
      options_(std::move(options)),
      info_(std::move(info)),
      started_(UtcNowIso()),
      // Checked before the lock file is made, so a refused folder is left as it was, and again
      // once the lock is held.
      lock_(lock.held() ? std::move(lock)
                        : (RequireOwnFolder(dir_, info_.command, options_),
                           FolderLock(dir_, info_.command, options_.out_option))) {
  RequireOwnFolder(dir_, info_.command, options_);
  work_dir_ = dir_;
  if (options_.mode == RunMode::kTransactional) {
    work_dir_ = JoinPath(dir_, kStaging);
    RemoveAll(work_dir_);  // left by a run that was killed outright
    EnsureDirectory(work_dir_);
  }
  // The manifest first: an in-place run that fails at any later point has claimed the folder
  // as its command's, and a staged one's staging area is recognisably tsrl's, so the next run
  // of the command may write there (RequireOwnFolder).
  WriteManifest("running", {});
  log_ = std::make_unique<log::FileLog>(Path("log.txt"), options_.resumed);
  log::Debug("{} {}: run folder {}{}", info_.command, options_.resumed ? "resumes" : "starts", dir_,
             options_.mode == RunMode::kTransactional ? " (outputs staged until complete)" : "");
  log::Debug("command line: {}", CommandLine(info_.argv));
  WriteFileAtomically(Path("config.yaml"), "# resolved by tsrl " + info_.command + " at " +
                                               started_ + "\n" + ConfigToYaml(config));
  std::string overrides = CommandLine(info_.argv) + "\n";
  if (options_.resumed && FileExists(Path("overrides.txt")))
    overrides = ReadFile(Path("overrides.txt")) + overrides;
  WriteFileAtomically(Path("overrides.txt"), overrides);
}

RunFolder::~RunFolder() {
  if (completed_) return;
  const bool interrupted = InterruptRequested();
  try {
    WriteManifest(interrupted ? "interrupted" : "failed", {});
    if (options_.mode == RunMode::kTransactional) {
      const std::string kept = JoinPath(dir_, kLastFailed);
      RemoveAll(kept);
      std::filesystem::rename(work_dir_, kept);
      log::Info("{} unchanged; the {} run's partial outputs and log are in {}", dir_,
                interrupted ? "interrupted" : "failed", kept);
      if (interrupted) SetInterruptAdvice(dir_ + " is unchanged; run the command again");
    } else if (interrupted) {
      std::vector<std::string> argv = info_.argv;
      if (std::find(argv.begin(), argv.end(), "--resume") == argv.end()) argv.push_back("--resume");
      if (FileExists(JoinPath(dir_, "checkpoint.pt")))
        SetInterruptAdvice("the last checkpoint in " + dir_ +
                           " is kept; resume with: " + CommandLine(argv));
      else
        SetInterruptAdvice("no checkpoint was written to " + dir_ + " yet; run again with: " +
                           CommandLine(argv) + " (it starts afresh there)");
    }
  } catch (...) {
    // Already unwinding from the real error (a full disk, say); it is the one to report.
  }
}

std::string RunFolder::Path(const std::string& name) const {
  if (IsProvenance(name)) return JoinPath(work_dir_, options_.prefix + name);
  return JoinPath(work_dir_, name);
}

void RunFolder::Complete(const std::map<std::string, std::string>& extra) {
  WriteManifest("complete", extra);
  if (options_.mode == RunMode::kTransactional) CommitStaged();
  completed_ = true;
}

void RunFolder::CommitStaged() {
  // Outputs first, the provenance last: a crash in between leaves the old manifest describing
  // a folder whose outputs are already new, which the next run's staging cleanup cannot see;
  // the window is one rename per file.
  std::vector<std::filesystem::path> outputs, provenance;
  for (const auto& entry : std::filesystem::directory_iterator(work_dir_)) {
    std::string name = entry.path().filename().string();
    if (name.rfind(options_.prefix, 0) == 0 && IsProvenance(name.substr(options_.prefix.size())))
      provenance.push_back(entry.path());
    else
      outputs.push_back(entry.path());
  }
  outputs.insert(outputs.end(), provenance.begin(), provenance.end());
  for (const auto& from : outputs) {
    std::filesystem::path to = std::filesystem::path(dir_) / from.filename();
    std::error_code ec;
    if (std::filesystem::is_directory(to, ec)) std::filesystem::remove_all(to, ec);
    std::filesystem::rename(from, to, ec);
    if (ec) throw RuntimeError("cannot move '" + from.string() + "' into place: " + ec.message());
  }
  RemoveAll(work_dir_);
  RemoveAll(JoinPath(dir_, kLastFailed));
  work_dir_ = dir_;
}

std::string ManifestValue(const std::string& dir, const std::string& prefix,
                          const std::string& key) {
  std::string path = JoinPath(dir, prefix + "manifest.yaml");
  if (!FileExists(path)) return "";
  const std::string head = key + ": ";
  for (const auto& line : Split(ReadFile(path), '\n')) {
    if (line.rfind(head, 0) != 0) continue;
    std::string value(Trim(line.substr(head.size())));
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"')
      value = value.substr(1, value.size() - 2);
    return value;
  }
  return "";
}

std::string RunStatus(const std::string& dir, const std::string& prefix) {
  return ManifestValue(dir, prefix, "status");
}

void RequireCompleteRun(const std::string& dir, const std::string& option, bool allow_incomplete) {
  std::string status = RunStatus(dir);
  if (status.empty() || status == "complete") return;
  std::string what =
      "'" + dir + "' (" + option + ") holds a run that did not complete (status: " + status + ")";
  if (!allow_incomplete)
    throw UsageError(what + "; finish it with --resume, or pass --allow-incomplete to use its " +
                     "best policy so far");
  log::Warn("{}; using its best policy so far (--allow-incomplete)", what);
}

void RunFolder::WriteManifest(const std::string& status,
                              const std::map<std::string, std::string>& extra) {
  char host[256] = "unknown";
  gethostname(host, sizeof host - 1);
  YAML::Emitter m;
  auto plain = [&m](const std::string& key, const std::string& value) {
    m << YAML::Key << key << YAML::Value << value;
  };
  m << YAML::BeginMap;
  plain("command", info_.command);
  plain("status", status);
  plain("tsrl_version", TsrlVersion());
  plain("git_commit", GitCommit());
  plain("build_type", BuildType());
  plain("started", started_);
  if (status != "running") plain("finished", UtcNowIso());
  if (options_.resumed) m << YAML::Key << "resumed" << YAML::Value << true;
  EmitQuoted(m, "host", host);
  plain("pid", std::to_string(::getpid()));
  plain("threads", std::to_string(info_.threads));
  m << YAML::Key << "seeds" << YAML::Value;
  if (info_.seeds.empty()) m << YAML::Flow;  // seeds: {}
  m << YAML::BeginMap;
  for (const auto& [k, v] : info_.seeds) plain(k, v);
  m << YAML::EndMap;
  EmitQuoted(m, "blas", DescribeBlas());
  {
    std::lock_guard<std::mutex> lock(g_facts_mutex);
    if (!Facts().count("libtorch")) EmitQuoted(m, "libtorch", "not linked");
    for (const auto& [k, v] : Facts()) EmitQuoted(m, k, v);
  }
  EmitQuotedList(m, "config_files", info_.config_files);
  EmitQuotedList(m, "overrides", info_.overrides);
  EmitQuoted(m, "command_line", CommandLine(info_.argv));
  for (const auto& [k, v] : extra) EmitQuoted(m, k, v);
  m << YAML::EndMap;
  if (!m.good()) throw RuntimeError("cannot write manifest.yaml: " + m.GetLastError());
  WriteFileAtomically(Path("manifest.yaml"), std::string(m.c_str()) + "\n");
}

}  // namespace tsrl
