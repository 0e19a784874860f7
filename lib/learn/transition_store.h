#pragma once
// A rollout's transitions as GAE needs them (learn/gae.h), for many agents whose transitions
// interleave in one rollout. An agent has at most one open transition: its next one closes it
// (next_index), or it ends its episode (terminal), or it bootstraps from the critic at the
// agent's next state (the rollout or the day ended before a successor). The stages store their
// observations and actions beside it, row for row, and the bootstrap states in the order
// Bootstrap() was called. Torch-free.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "learn/gae.h"

namespace tsrl {

class TransitionStore {
 public:
  // Up to `agents` transitions open at once. With `discounted`, each row carries its own discount
  // to the next state, gamma per step its reward spans (Stage II: a decision's transition spans
  // the macro steps until the next decision); otherwise GAE discounts every row by gamma.
  TransitionStore(int agents, double gamma, bool discounted);

  // No rows and no open transitions.
  void Clear();
  int rows() const { return static_cast<int>(rewards_.size()); }

  // Opens row rows() for `agent`; the agent's open transition, if any, continues into it.
  int Open(int agent);
  bool is_open(int agent) const { return open_[agent] >= 0; }
  // Adds `reward` to the agent's open transition, discounted by the steps since it opened, and
  // counts one more step.
  void AddReward(int agent, float reward);
  // The agent's open transition ends its episode: nothing after it counts.
  void Terminate(int agent);
  // The agent's open transition bootstraps from the critic at the agent's current state, which
  // the caller stores as bootstrap state number bootstraps() - 1. Returns false, storing
  // nothing, when the agent has no open transition.
  bool Bootstrap(int agent);
  // The agent's open transition ends without a successor or a bootstrap (value 0 after it).
  void Drop(int agent) { open_[agent] = -1; }
  size_t bootstraps() const { return boot_rows_.size(); }

  // GAE's input from the rows' values and the critic's values at the bootstrap states.
  GaeInput ForGae(const std::vector<float>& values, const std::vector<float>& boot_values) const;

 private:
  void Close(int agent);

  double gamma_;
  bool discounted_;
  std::vector<float> rewards_, discounts_;
  std::vector<uint8_t> terminal_;
  std::vector<int> next_, boot_rows_;
  std::vector<int> open_;         // per agent: its open row, or -1
  std::vector<double> discount_;  // per agent: gamma^(steps since its open row opened)
};

}  // namespace tsrl
