#include "learn/transition_store.h"

#include <stdexcept>

namespace tsrl {

TransitionStore::TransitionStore(int agents, double gamma, bool discounted)
    : gamma_(gamma), discounted_(discounted), open_(agents, -1), discount_(agents, 1.0) {}

void TransitionStore::Clear() {
  rewards_.clear();
  discounts_.clear();
  terminal_.clear();
  next_.clear();
  boot_rows_.clear();
  std::fill(open_.begin(), open_.end(), -1);
}

void TransitionStore::Close(int agent) {
  if (discounted_) discounts_[open_[agent]] = static_cast<float>(discount_[agent]);
  open_[agent] = -1;
}

int TransitionStore::Open(int agent) {
  const int row = rows();
  rewards_.push_back(0.f);
  terminal_.push_back(0);
  next_.push_back(-1);
  if (discounted_) discounts_.push_back(static_cast<float>(gamma_));
  if (open_[agent] >= 0) {
    next_[open_[agent]] = row;
    Close(agent);
  }
  open_[agent] = row;
  discount_[agent] = 1;
  return row;
}

void TransitionStore::AddReward(int agent, float reward) {
  rewards_[open_[agent]] += static_cast<float>(discount_[agent]) * reward;
  discount_[agent] *= gamma_;
}

void TransitionStore::Terminate(int agent) {
  terminal_[open_[agent]] = 1;
  Close(agent);
}

bool TransitionStore::Bootstrap(int agent) {
  if (open_[agent] < 0) return false;
  boot_rows_.push_back(open_[agent]);
  Close(agent);
  return true;
}

GaeInput TransitionStore::ForGae(const std::vector<float>& values,
                                 const std::vector<float>& boot_values) const {
  if (values.size() != rewards_.size() || boot_values.size() != boot_rows_.size())
    throw std::invalid_argument("TransitionStore::ForGae: values do not match the rows");
  GaeInput in;
  in.rewards = rewards_;
  in.values = values;
  in.terminal = terminal_;
  in.next_index = next_;
  in.discounts = discounts_;
  in.next_values.assign(rewards_.size(), 0.f);
  for (size_t k = 0; k < boot_rows_.size(); ++k) in.next_values[boot_rows_[k]] = boot_values[k];
  return in;
}

}  // namespace tsrl
