#include "learn/teacher.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "core/plan/fork_lookahead.h"
#include "core/policy/heuristics.h"
#include "core/policy/learned_speed.h"
#include "core/policy/registry.h"
#include "core/sim/env.h"
#include "core/util/atomic_file.h"
#include "core/util/byte_stream.h"
#include "core/util/error.h"
#include "core/util/rng.h"
#include "core/util/sha256.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

struct LabelRecord {
  uint64_t state;
  int32_t uav, task;
};
static_assert(sizeof(LabelRecord) == 16);

// A file descriptor closed on scope exit, holding a flock while it is open.
class LockedFile {
 public:
  LockedFile(const std::string& path, int flags, int lock) {
    fd_ = ::open(path.c_str(), flags | O_CLOEXEC, 0644);
    if (fd_ < 0) return;
    while (::flock(fd_, lock) != 0 && errno == EINTR) {
    }
  }
  ~LockedFile() {
    if (fd_ >= 0) ::close(fd_);  // releases the lock
  }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

// The key of the state a label answers: the simulator's state, which decision of the macro
// step it is, and the episode (its day and seed).
uint64_t StateKey(const SensingEnv& env, const DispatchObservation& obs) {
  return DeriveSeed(env.StateDigest(), {uint64_t(obs.decision),
                                        uint64_t(uint32_t(env.day().date.days)), env.day().seed});
}

}  // namespace

LabelMemo::LabelMemo(std::string dir, const std::string& world) {
  if (dir.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw UsageError("--teacher-memo " + dir + ": cannot make the folder: " + ec.message());
  path_ = JoinPath(dir, "labels-" + world.substr(0, 32) + ".bin");
  Read();
}

LabelMemo::~LabelMemo() {
  try {
    Flush();
  } catch (...) {  // a memo that cannot be written costs only the time to label again
  }
}

void LabelMemo::Read() {
  LockedFile file(path_, O_RDONLY, LOCK_SH);
  if (file.fd() < 0) return;  // no memo yet
  LabelRecord r;
  // A record cut short by a writer killed mid-write is left out.
  while (::read(file.fd(), &r, sizeof r) == static_cast<ssize_t>(sizeof r))
    labels_[r.state] = {r.uav, r.task};
}

bool LabelMemo::Find(uint64_t state, MacroAction* label) const {
  const auto it = labels_.find(state);
  if (it == labels_.end()) return false;
  *label = it->second;
  ++hits_;
  return true;
}

void LabelMemo::Add(uint64_t state, MacroAction label) {
  labels_[state] = label;
  if (path_.empty()) return;
  unwritten_.emplace_back(state, label);
  if (unwritten_.size() >= 256) Flush();
}

void LabelMemo::Flush() {
  if (path_.empty() || unwritten_.empty()) return;
  std::vector<LabelRecord> records;
  for (const auto& [state, label] : unwritten_) records.push_back({state, label.uav, label.task});
  LockedFile file(path_, O_WRONLY | O_CREAT | O_APPEND, LOCK_EX);
  if (file.fd() < 0)
    throw RuntimeError("cannot write the teacher's memo " + path_ + ": " + std::strerror(errno));
  const size_t bytes = records.size() * sizeof(LabelRecord);
  if (::write(file.fd(), records.data(), bytes) != static_cast<ssize_t>(bytes))
    throw RuntimeError("cannot write the teacher's memo " + path_ + ": " + std::strerror(errno));
  unwritten_.clear();
}

std::string TeacherWorld(const Config& config, const std::string& low_fingerprint,
                         const std::string& city_digest) {
  Sha256 sha;
  for (const std::string& key : ConfigKeys()) {
    if (key.starts_with("reward.") || key.starts_with("low.") || key.starts_with("high.") ||
        key.starts_with("stats."))
      continue;
    sha.Update(key + "=" + ConfigValueText(config, key) + "\n");
  }
  sha.Update("low=" + low_fingerprint + "\ncity=" + city_digest + "\n");
  return sha.HexDigest();
}

std::string CityDigest(const std::string& data_dir) {
  Sha256 sha;
  for (const char* name : {"orders.csv", "days.csv", "meta.yaml", "weather.csv"}) {
    const std::string path = JoinPath(data_dir, name);
    sha.Update(std::string(name) + "=" + (FileExists(path) ? Sha256OfFile(path) : "-") + "\n");
  }
  return sha.HexDigest();
}

DemonstrationTeacher::DemonstrationTeacher(const Config& config, const ScenarioSource* source,
                                           const LowModel& low, const std::string& low_fingerprint,
                                           const std::string& city_digest,
                                           const std::string& memo_dir, WorkerPool* pool)
    : config_(config), source_(source), low_(low), pool_(pool) {
  if (config_.high.train.teacher == Teacher::kSfg) {
    dispatcher_ = std::make_unique<SensingFirstGreedy>();
    return;
  }
  ComponentContext context;
  context.config = &config_;
  dispatcher_ = MakeDispatcher("rollout", context);
  memo_ =
      std::make_unique<LabelMemo>(memo_dir, TeacherWorld(config_, low_fingerprint, city_digest));
}

DemonstrationTeacher::~DemonstrationTeacher() = default;

const char* DemonstrationTeacher::name() const { return memo_ ? "Rollout" : "SFG"; }

void DemonstrationTeacher::StartDay(SensingEnv* env, uint64_t episode_seed) {
  if (const PlanSpec* spec = dispatcher_->plan_spec()) {
    if (env != env_) {  // the forks are of this environment's episodes from now on
      // They fly a controller like the episode's: the run's frozen one.
      PlanningResources resources{
          source_, [this] { return std::make_unique<LearnedSpeedController>(low_); }, pool_};
      lookahead_ = std::make_unique<ForkingLookahead>(config_, env, *spec, std::move(resources));
      dispatcher_->SetLookahead(lookahead_.get());
    }
    lookahead_->Start(episode_seed);
  }
  env_ = env;
  dispatcher_->Reset(episode_seed);
}

MacroAction DemonstrationTeacher::Label(const DispatchObservation& obs) {
  ++labels_;
  if (!memo_) return dispatcher_->Decide(obs);
  const uint64_t state = StateKey(*env_, obs);
  MacroAction label;
  if (memo_->Find(state, &label)) return label;
  label = dispatcher_->Decide(obs);
  memo_->Add(state, label);
  return label;
}

}  // namespace tsrl
