#pragma once
// `eval --trace`: steps.csv (one row per UAV per micro step) and events.csv (every event, at its
// exact time), from which an episode's profit can be recomputed (docs/formats.md §7). Besides
// the simulator's events, events.csv says when each task's window opens (`sensing_open`), so a
// replay can show a task from the moment it could be taken.

#include <string>
#include <vector>

#include "core/sim/env.h"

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

}  // namespace tsrl
