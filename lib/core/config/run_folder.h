#pragma once
// Provenance of a run (docs/formats.md §5): every output folder gets the fully resolved
// config.yaml, the raw command line in overrides.txt, manifest.yaml (version, commit, seeds,
// threads, BLAS, libtorch, start and end time, status) and log.txt (the full diagnostic log).
// The manifest says `status: running` until the run ends, so a killed run is recognisable. A
// folder has one writer at a time (FolderLock).

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/config/config.h"
#include "core/util/folder_lock.h"
#include "core/util/log.h"

namespace tsrl {

struct RunInfo {
  std::string command;            // subcommand name, e.g. "preprocess"
  std::vector<std::string> argv;  // the raw command line
  std::vector<std::string> config_files;
  std::vector<std::string> overrides;  // --set values in order
  std::map<std::string, std::string> seeds;
  int threads = 1;
};

// How a run writes its folder (docs/running.md §1).
enum class RunMode {
  // Outputs go straight into the folder as the run goes, and `--resume` continues them
  // (training: checkpoints, curves).
  kIncremental,
  // Outputs are staged in DIR/.staging and moved into the folder only when the run completes,
  // so a run that fails or is interrupted changes nothing that was there (preprocess, eval,
  // fetch-weather). Its partial files and log are kept in DIR/last-failed-run/.
  kTransactional,
};

struct RunFolderOptions {
  RunMode mode = RunMode::kIncremental;
  // Prefix of the provenance files when several commands share a folder (fetch-weather writes
  // weather_config.yaml, weather_manifest.yaml, weather_log.txt into a city folder).
  std::string prefix;
  // An incremental run continuing the one in the folder: its log and overrides.txt are
  // appended to, not replaced.
  bool resumed = false;
  // A prefixed run may also write into the folders of these commands (fetch-weather into a
  // preprocess city folder).
  std::vector<std::string> joins;
  // Files the caller put in the folder for this run before it starts (a sweep cell's cell.log;
  // "slurm-*" for names that start so).
  std::vector<std::string> expected;
  // Other commands whose runs in this folder this command continues as its own (a sweep cell,
  // run by `tsrl sweep` or by `tsrl ablate`).
  std::vector<std::string> same_as;
  // What the user named the folder with, for the messages that ask for another one: "--out",
  // or tsrl.evaluate's "out=".
  std::string out_option = "--out";

  static RunFolderOptions Staged(std::string prefix = "", std::vector<std::string> joins = {}) {
    RunFolderOptions o;
    o.mode = RunMode::kTransactional;
    o.prefix = std::move(prefix);
    o.joins = std::move(joins);
    return o;
  }
  static RunFolderOptions InPlace(bool resumed) {
    RunFolderOptions o;
    o.resumed = resumed;
    return o;
  }
};

// Refuses (UsageError, exit 2) to let `command` write into `dir` when the folder belongs to
// someone else: another command's run (its manifest names it), or a folder with files tsrl did
// not write (no manifest). A new or empty folder, or one of the same command's runs, passes;
// `options.joins` lets a prefixed run into those commands' folders. Reads only.
void RequireOwnFolder(const std::string& dir, const std::string& command,
                      const RunFolderOptions& options = {});

class RunFolder {
 public:
  // Takes the folder's lock (unless `lock` already holds it), checks that the folder is this
  // command's (RequireOwnFolder), opens its log.txt and writes the provenance files with
  // `status: running`. Throws UsageError when another process writes the folder or it belongs
  // to someone else.
  RunFolder(std::string dir, const Config& config, RunInfo info, RunFolderOptions options = {},
            FolderLock lock = {});
  // A run that ends before Complete() is marked `status: failed`, or `interrupted` after a
  // signal; a transactional one moves its staged files to DIR/last-failed-run/.
  ~RunFolder();
  RunFolder(const RunFolder&) = delete;
  RunFolder& operator=(const RunFolder&) = delete;

  // Rewrites the manifest with the end time, `status: complete` and any extra facts, and (for
  // a transactional run) moves the staged outputs into the folder.
  void Complete(const std::map<std::string, std::string>& extra = {});

  const std::string& dir() const { return dir_; }
  // Where output `name` is written while the run goes: in the staging folder for a
  // transactional run, in the folder itself otherwise.
  std::string Path(const std::string& name) const;
  const std::string& work_dir() const { return work_dir_; }

 private:
  void WriteManifest(const std::string& status, const std::map<std::string, std::string>& extra);
  void CommitStaged();

  std::string dir_, work_dir_;
  RunFolderOptions options_;
  RunInfo info_;
  std::string started_;
  FolderLock lock_;
  std::unique_ptr<log::FileLog> log_;
  bool completed_ = false;
};

// The `status` of the run in `dir` (running, complete, failed, interrupted), "" when the folder
// has no manifest.yaml. `prefix` as in RunFolderOptions.
std::string RunStatus(const std::string& dir, const std::string& prefix = "");
// One top-level value of the manifest in `dir` (unquoted), "" when absent.
std::string ManifestValue(const std::string& dir, const std::string& prefix,
                          const std::string& key);
// A run folder another command reads (`eval --model`, `train-high --low`) must hold a run that
// completed: throws UsageError naming `option` and the status otherwise, unless
// `allow_incomplete`, which only warns. A folder without a manifest passes.
void RequireCompleteRun(const std::string& dir, const std::string& option, bool allow_incomplete);

// Facts a library linked into the binary wants recorded (e.g. the libtorch version).
void SetManifestFact(const std::string& key, const std::string& value);
// The BLAS library in use, as OpenBLAS reports itself, or what libblas.so.3 points to.
std::string DescribeBlas();
// Gives OpenBLAS `threads` threads when it is linked in (a no-op otherwise). OpenBLAS built with
// OpenMP follows the calling thread's OpenMP setting but reports the core count it started with
// until a call needs more than one thread; setting it here makes the manifest say what it runs.
void SetBlasThreads(int threads);
std::string CommandLine(const std::vector<std::string>& argv);

}  // namespace tsrl
