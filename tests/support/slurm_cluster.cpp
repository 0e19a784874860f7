#include "support/slurm_cluster.h"

#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <thread>

#include "core/util/subprocess.h"

namespace tsrl::testing {

namespace {

// A port the kernel says is free now (bind to port 0, read it back, release it).
int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  int port = -1;
  if (fd >= 0 && ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  if (fd >= 0) ::close(fd);
  return port;
}

std::string ShortHostname() {
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  std::string name(host);
  return name.substr(0, name.find('.'));
}

std::string UserName() {
  const passwd* pw = ::getpwuid(::getuid());
  return pw ? pw->pw_name : "root";
}

// Starts a daemon in the foreground in its own session, so the test's signals do not reach it.
int StartDaemon(const std::string& binary, const std::string& conf, const std::string& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setsid();
    std::FILE* out = std::freopen(log.c_str(), "a", stdout);
    std::FILE* err = std::freopen(log.c_str(), "a", stderr);
    (void)out;
    (void)err;
    ::setenv("SLURM_CONF", conf.c_str(), 1);
    ::execl(binary.c_str(), binary.c_str(), "-D", "-f", conf.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

bool Alive(int pid) { return pid > 0 && ::waitpid(pid, nullptr, WNOHANG) == 0; }

void Stop(int pid) {
  if (pid <= 0) return;
  ::kill(pid, SIGTERM);
  if (!WaitFor(10, [pid] { return ::waitpid(pid, nullptr, WNOHANG) == pid; })) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
  }
}

}  // namespace

bool SlurmCluster::Installed() {
  for (const char* path : {"/usr/sbin/slurmctld", "/usr/sbin/slurmd", "/usr/bin/sbatch",
                           "/usr/bin/squeue", "/usr/bin/sinfo"})
    if (::access(path, X_OK) != 0) return false;
  return true;
}

SlurmCluster::SlurmCluster(int cpus) {
  const std::string d = dir_.path();
  conf_ = d + "/slurm.conf";
  const int controller_port = FreePort(), node_port = FreePort();
  if (controller_port <= 0 || node_port <= 0 || controller_port == node_port) {
    error_ = "no free ports for the daemons";
    return;
  }
  const std::string host = ShortHostname(), user = UserName();
  ::mkdir((d + "/state").c_str(), 0755);
  ::mkdir((d + "/spool").c_str(), 0755);
  std::ofstream conf(conf_);
  conf << "ClusterName=tsrltest\nSlurmctldHost=" << host << "(127.0.0.1)\n"
       << "SlurmUser=" << user << "\nSlurmdUser=" << user << "\n"
       << "SlurmctldPort=" << controller_port << "\nSlurmdPort=" << node_port << "\n"
       << "AuthType=auth/none\nCredType=cred/none\n"
       << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
       << "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n"
       << "SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nMpiDefault=none\n"
       << "ReturnToService=2\nMailProg=/bin/true\n"
       << "SchedulerParameters=batch_sched_delay=0,sched_min_interval=0\n"
       << "StateSaveLocation=" << d << "/state\nSlurmdSpoolDir=" << d << "/spool\n"
       << "SlurmctldPidFile=" << d << "/slurmctld.pid\nSlurmdPidFile=" << d << "/slurmd.pid\n"
       << "SlurmctldLogFile=" << d << "/slurmctld.log\nSlurmdLogFile=" << d << "/slurmd.log\n"
       << "NodeName=" << host << " NodeAddr=127.0.0.1 CPUs=" << cpus << " RealMemory=4000\n"
       << "PartitionName=test Nodes=" << host << " Default=YES MaxTime=INFINITE State=UP\n";
  conf.close();
  controller_pid_ = StartDaemon("/usr/sbin/slurmctld", conf_, d + "/slurmctld.out");
  node_pid_ = StartDaemon("/usr/sbin/slurmd", conf_, d + "/slurmd.out");
  // Ready when our node is idle and both of our daemons still run (sinfo alone could be
  // answered by another cluster on the same port).
  ready_ = WaitFor(30, [this] {
    return Alive(controller_pid_) && Alive(node_pid_) &&
           Client({"sinfo", "-h", "-o", "%t"}) == "idle\n";
  });
  if (!ready_) error_ = "the cluster did not become idle:\n" + Logs();
}

SlurmCluster::~SlurmCluster() {
  if (Alive(controller_pid_)) {
    Client({"scancel", "--user=" + UserName()});
    WaitFor(20, [this] { return Client({"squeue", "-h"}).empty(); });
  }
  Stop(node_pid_);
  Stop(controller_pid_);
}

std::string SlurmCluster::Client(const std::vector<std::string>& argv) const {
  try {
    return RunCapturing(argv, {ConfEnv()}).out;
  } catch (const std::exception&) {
    return "";  // the client is missing: as if it had said nothing
  }
}

bool SlurmCluster::WaitForJob(const std::string& id, double seconds) const {
  return WaitFor(seconds, [&] { return Client({"squeue", "-h", "-j", id}).empty(); });
}

std::string SlurmCluster::ShowJob(const std::string& id) const {
  return Client({"scontrol", "-o", "show", "job", id});
}

std::string SlurmCluster::Logs() const {
  std::string text;
  for (const char* name : {"slurmctld.log", "slurmd.log", "slurmctld.out", "slurmd.out"}) {
    std::ifstream in(dir_.path() + "/" + name);
    std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (content.size() > 3000) content = content.substr(content.size() - 3000);
    text += std::string("--- ") + name + "\n" + content;
  }
  return text;
}

}  // namespace tsrl::testing
