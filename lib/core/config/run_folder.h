#pragma once
// Provenance of a run: every output folder gets the fully resolved config.yaml, the raw command
// line in overrides.txt, and manifest.yaml (version, commit, seeds, threads, BLAS, libtorch,
// start and end time, status). The manifest says `status: running` until Complete() rewrites
// it, so a killed run is recognisable.

#include <map>
#include <string>
#include <vector>

#include "core/config/config.h"

namespace tsrl {

struct RunInfo {
  std::string command;            // subcommand name, e.g. "preprocess"
  std::vector<std::string> argv;  // the raw command line
  std::vector<std::string> config_files;
  std::vector<std::string> overrides;  // --set values in order
  std::map<std::string, std::string> seeds;
  int threads = 1;
};

class RunFolder {
 public:
  // Creates `dir` and writes the three provenance files. `prefix` names them when several
  // commands share one folder (fetch-weather writes weather_config.yaml etc. into a city folder).
  RunFolder(std::string dir, const Config& config, RunInfo info, std::string prefix = "");
  // A run that ends by an exception before Complete() is marked `status: failed`.
  ~RunFolder();
  RunFolder(const RunFolder&) = delete;
  RunFolder& operator=(const RunFolder&) = delete;

  // Rewrites the manifest with the end time, `status: complete` and any extra facts.
  void Complete(const std::map<std::string, std::string>& extra = {});

  const std::string& dir() const { return dir_; }
  std::string Path(const std::string& name) const;

 private:
  void WriteManifest(const std::string& status, const std::map<std::string, std::string>& extra);

  std::string dir_, prefix_;
  RunInfo info_;
  std::string started_;
  bool completed_ = false;
  int uncaught_at_start_ = 0;
};

// Facts a library linked into the binary wants recorded (e.g. the libtorch version).
void SetManifestFact(const std::string& key, const std::string& value);
// The BLAS library in use, as OpenBLAS reports itself, or what libblas.so.3 points to.
std::string DescribeBlas();
std::string UtcNowIso();
std::string CommandLine(const std::vector<std::string>& argv);

}  // namespace tsrl
