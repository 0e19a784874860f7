#pragma once
// The teacher a Stage II clone learns from (high.train.teacher, docs/methods.md §14): SFG, or
// the Rollout planner over SFG (§17) on the futures rollout.future says, playing its forks under
// the run's frozen velocity controller. A Rollout label costs a lookahead of many forks, so its
// labels are kept in a memo shared by every run that would ask the same question: the key is
// the teacher's whole world (the city's files, every config key the simulator, the planner and
// the velocity controller read, the controller's weights), a label's the episode's state at
// the decision. Training may use a clairvoyant teacher; the policy it trains still decides from
// its observation alone.

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/config/config.h"
#include "core/infer/low_model.h"
#include "core/policy/policy.h"
#include "core/sim/scenario.h"

namespace tsrl {

class ForkingLookahead;
class SensingEnv;
class WorkerPool;

// Labels by state, in memory, and in a file of a memo folder: `<dir>/labels-<world>.bin`, one
// 16-byte record (state key, UAV, task) per label, appended under a file lock so that runs side
// by side share it. An empty folder name keeps them in memory only.
class LabelMemo {
 public:
  LabelMemo(std::string dir, const std::string& world);
  ~LabelMemo();  // writes the labels not yet written
  bool Find(uint64_t state, MacroAction* label) const;
  void Add(uint64_t state, MacroAction label);
  // Appends the new labels to the file (every few hundred, and at the end).
  void Flush();
  const std::string& path() const { return path_; }
  int64_t hits() const { return hits_; }
  int64_t size() const { return static_cast<int64_t>(labels_.size()); }

 private:
  void Read();

  std::string path_;
  std::unordered_map<uint64_t, MacroAction> labels_;
  std::vector<std::pair<uint64_t, MacroAction>> unwritten_;
  mutable int64_t hits_ = 0;
};

class DemonstrationTeacher {
 public:
  // `low` flies the planner's forks (the run's frozen controller); `source` is the city (the
  // sampled futures' train days); `memo_dir` shares Rollout's labels ("": this run only);
  // `pool` runs the forks (null: one thread).
  DemonstrationTeacher(const Config& config, const ScenarioSource* source, const LowModel& low,
                       const std::string& low_fingerprint, const std::string& city_digest,
                       const std::string& memo_dir, WorkerPool* pool);
  ~DemonstrationTeacher();

  const char* name() const;
  // A new day on `env`, after its Reset.
  void StartDay(SensingEnv* env, uint64_t episode_seed);
  // The teacher's decision on `obs`, an observation of the current state of StartDay's env.
  MacroAction Label(const DispatchObservation& obs);

  int64_t labels() const { return labels_; }
  int64_t memo_hits() const { return memo_ ? memo_->hits() : 0; }
  std::string memo_path() const { return memo_ ? memo_->path() : ""; }

 private:
  Config config_;
  std::unique_ptr<Dispatcher> dispatcher_;
  const ScenarioSource* source_;
  LowModel low_;
  WorkerPool* pool_;
  std::unique_ptr<ForkingLookahead> lookahead_;
  std::unique_ptr<LabelMemo> memo_;
  SensingEnv* env_ = nullptr;
  int64_t labels_ = 0;
};

// What a teacher's labels depend on beside the state (a hex digest): every config key but the
// training's own (reward.*, low.*, high.*, stats.*), the velocity controller and the city.
std::string TeacherWorld(const Config& config, const std::string& low_fingerprint,
                         const std::string& city_digest);
// The digest of a city folder's files that make its scenarios.
std::string CityDigest(const std::string& data_dir);

}  // namespace tsrl
