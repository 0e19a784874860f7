// The networks the Stage II trainer trains, one line each, by the learned method's name
// (core/policy/learned_methods.cpp lists the same names with their labels and inference).

#include "learn/d2sn_net.h"
#include "learn/deco_net.h"
#include "learn/dispatch_learner.h"
#include "learn/dispatch_net.h"
#include "learn/dyps_net.h"
#include "learn/smore_net.h"

namespace tsrl {

const std::vector<LearnerSpec>& Learners() {
  static const std::vector<LearnerSpec> learners = {
      {"tsrl", [](const Config& c) { return MakeTsrlLearner(c, DispatchVariant::kFactorised); }},
      {"wo-sd", [](const Config& c) { return MakeTsrlLearner(c, DispatchVariant::kSingleStage); }},
      {"deco", MakeDecoLearner},
      {"smore", MakeSmoreLearner},
      {"d2sn", MakeD2snLearner},
      {"dyps", MakeDypsLearner, /*uav_permutation_equivariant=*/false},
  };
  return learners;
}

}  // namespace tsrl
