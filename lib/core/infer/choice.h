#pragma once
// Choosing among masked logits, shared by the torch-free dispatch policies: masked entries hold
// kMaskedLogit (the learners use the same value in libtorch).

#include <vector>

#include "core/util/rng.h"

namespace tsrl {

inline constexpr float kMaskedLogitF = -1e9f;

// Softmax of n logits into *p (doubles; masked entries get 0 to machine precision).
void SoftmaxOf(const float* logits, int n, std::vector<double>* p);
// The argmax (greedy) or a sample from the softmax with `rng`, never a masked entry.
int ChooseIndex(const float* logits, int n, bool greedy, Rng* rng);

}  // namespace tsrl
