#pragma once
// A throwaway single-node Slurm cluster for tests: slurmctld and slurmd on localhost, on free
// ports, as the current user, with AuthType=auth/none, every file in a temporary folder.
// The destructor cancels the jobs and stops both daemons by their PIDs (never with `scontrol
// shutdown`, which could reach another cluster), so a failing test leaves nothing running.

#include <string>
#include <vector>

#include "support/test_support.h"

namespace tsrl::testing {

class SlurmCluster {
 public:
  // Whether the Slurm daemons and clients are installed (tests skip when they are not).
  static bool Installed();
  // Starts the cluster and waits until its node is idle; `error()` says why when it fails.
  explicit SlurmCluster(int cpus);
  ~SlurmCluster();
  SlurmCluster(const SlurmCluster&) = delete;
  SlurmCluster& operator=(const SlurmCluster&) = delete;

  bool ready() const { return ready_; }
  const std::string& error() const { return error_; }
  // "SLURM_CONF=..." for the environment of commands that talk to this cluster.
  std::string ConfEnv() const { return "SLURM_CONF=" + conf_; }
  // Waits until job `id` has left the queue; false on timeout.
  bool WaitForJob(const std::string& id, double seconds) const;
  // `scontrol -o show job ID` (state and exit code of each array task).
  std::string ShowJob(const std::string& id) const;
  std::string Logs() const;  // the daemons' logs, for failure messages

 private:
  // A client command's stdout, run against this cluster (no shell).
  std::string Client(const std::vector<std::string>& argv) const;

  TempDir dir_;
  std::string conf_;
  int controller_pid_ = -1, node_pid_ = -1;
  bool ready_ = false;
  std::string error_;
};

}  // namespace tsrl::testing
