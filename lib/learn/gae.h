#pragma once
// Generalised advantage estimation over interleaved multi-agent rollouts (torch-free).
//
// Row i is one transition of some agent. next_index[i] is the row of the same agent's next
// transition in this rollout, or -1 when the rollout ends before it (then next_value[i], the
// critic at the next state, bootstraps) or the transition was terminal. terminal[i] means the
// agent's episode ended (no bootstrap); an episode cut by the time limit is not terminal: it
// bootstraps from next_value (docs/methods.md §12).
//
//   delta_i = r_i + gamma (1 - terminal_i) V(s'_i) - V(s_i)
//   A_i     = delta_i + gamma lambda (1 - terminal_i) A_{next_index[i]}   (0 when next_index < 0)
//   R_i     = A_i + V(s_i)
// where V(s'_i) = values[next_index[i]] when next_index[i] >= 0, else next_value[i].

#include <cstdint>
#include <vector>

namespace tsrl {

struct GaeInput {
  std::vector<float> rewards, values, next_values;
  std::vector<uint8_t> terminal;
  std::vector<int> next_index;
  // Optional per-row discount to the next state, replacing gamma (a macro transition that spans
  // several macro steps without a decision is discounted gamma^steps).
  std::vector<float> discounts;
};

void ComputeGae(const GaeInput& in, double gamma, double lambda, std::vector<float>* advantages,
                std::vector<float>* returns);

}  // namespace tsrl
