#include "learn/gae.h"

#include <stdexcept>

namespace tsrl {

void ComputeGae(const GaeInput& in, double gamma, double lambda, std::vector<float>* advantages,
                std::vector<float>* returns) {
  const int n = static_cast<int>(in.rewards.size());
  advantages->assign(n, 0.f);
  returns->assign(n, 0.f);
  for (int i = n - 1; i >= 0; --i) {
    const int next = in.next_index[i];
    if (next >= 0 && next <= i) throw std::invalid_argument("GAE: next_index must point forward");
    const double live = in.terminal[i] ? 0.0 : 1.0;
    const double g = in.discounts.empty() ? gamma : in.discounts[i];
    const double next_v = next >= 0 ? in.values[next] : in.next_values[i];
    const double delta = in.rewards[i] + g * live * next_v - in.values[i];
    const double carry = next >= 0 ? (*advantages)[next] : 0.0;
    (*advantages)[i] = static_cast<float>(delta + g * lambda * live * carry);
    (*returns)[i] = (*advantages)[i] + in.values[i];
  }
}

}  // namespace tsrl
