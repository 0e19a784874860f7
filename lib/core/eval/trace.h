#pragma once
// `eval --trace`: steps.csv (one row per UAV per micro step) and events.csv (every event, at its
// exact time), from which an episode's profit can be recomputed (docs/formats.md §7).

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
  void FlushEvents();
  const DayScenario& day_;
  Projection projection_;
  std::string prefix_;  // "date,seed,"
  std::vector<SimEvent> pending_;
  std::string steps_, events_;
};

}  // namespace tsrl
