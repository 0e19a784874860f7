#pragma once
// `eval --trace`: steps.csv (one row per UAV per micro step) and events.csv (every event, at its
// exact time), from which an episode's profit can be recomputed (docs/formats.md §7). Besides
// the simulator's events, events.csv says when each task's window opens (`sensing_open`), so a
// replay can show a task from the moment it could be taken.

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/sim/env.h"
#include "core/util/atomic_file.h"
#include "core/util/sha256.h"

namespace tsrl {

class TraceRecorder : public EventSink {
 public:
  explicit TraceRecorder(const DayScenario& day);
  void OnEvent(const SimEvent& event) override;
  void OnMicroStepEnd(const SensingEnv& env) override;

  // CSV bodies without headers.
  const std::string& steps() const { return steps_; }
  const std::string& events() const { return events_; }

  static std::string StepsHeader();
  static std::string EventsHeader();

 private:
  // A simulator event, or (opens_task) the opening of task `event.task`'s window.
  struct PendingEvent {
    SimEvent event;
    bool opens_task = false;
  };
  void QueueOpenedTasks(double t_end);
  void FlushEvents();
  const DayScenario& day_;
  Projection projection_;
  std::string prefix_;                 // "date,seed,"
  std::vector<int> tasks_by_opening_;  // task indices by window start
  size_t opened_ = 0;                  // how many of them have opened
  std::vector<PendingEvent> pending_;
  std::string steps_, events_;
};

// A trace folder's trace.yaml (docs/formats.md §7.3), written after its steps.csv and events.csv
// are in place: a folder that has one is complete, and its row counts and checksums tell a
// reader a file that was cut short or edited since.
struct TraceManifest {
  std::string status = "complete";
  int64_t episodes = 0;
  int64_t steps_rows = 0, events_rows = 0;  // data rows, without the header
  std::string steps_csv_sha256, events_csv_sha256;
  std::string tsrl_version;
};
inline constexpr const char* kTraceManifestFile = "trace.yaml";

// Writes DIR/trace.yaml atomically.
void WriteTraceManifest(const std::string& dir, const TraceManifest& manifest);
// DIR/trace.yaml, or nullopt when there is none (a trace written by a tsrl before it existed).
// Throws UsageError naming the file, and the line where it can, for one it cannot read.
std::optional<TraceManifest> ReadTraceManifest(const std::string& dir);

// Writes the traces of finished episodes in job order, one folder per (method, fleet size), as
// they arrive from eval's workers: only episodes that finished ahead of an earlier one wait in
// memory, not the whole evaluation. A folder is committed (its two files renamed into place,
// then its trace.yaml) when the first episode of the next one arrives, or at Finish().
// Refuses (UsageError) a --trace folder that holds anything but traces: it must be new, empty,
// or hold only trace folders (<method>_u<n>/ with steps.csv), so a trace never replaces a
// user's files. Reads only.
void RequireTraceFolder(const std::string& dir);

class TraceWriter {
 public:
  // `folder_of_job[k]` is the subfolder of `dir` that job k's episode goes to.
  TraceWriter(std::string dir, std::vector<std::string> folder_of_job);
  void Add(size_t job, std::string steps, std::string events);
  // Commits the last folder (every job must have been added).
  void Finish();

 private:
  // One CSV of the open folder, with what trace.yaml records of it.
  struct CountedFile {
    explicit CountedFile(const std::string& path) : file(path) {}
    void Write(std::string_view text);
    AtomicFileWriter file;
    Sha256 hash;
    int64_t lines = 0;
  };
  void Open(const std::string& folder);
  void Commit();

  std::string dir_;
  std::vector<std::string> folder_of_job_;
  std::mutex mutex_;
  size_t next_ = 0;
  std::map<size_t, std::pair<std::string, std::string>> waiting_;
  std::string open_;
  int64_t open_episodes_ = 0;
  std::unique_ptr<CountedFile> steps_, events_;
};

}  // namespace tsrl
