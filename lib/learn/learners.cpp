#include "learn/learners.h"

#include "core/infer/weights.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/strings.h"
#include "learn/d2sn_net.h"
#include "learn/deco_net.h"
#include "learn/dyps_net.h"
#include "learn/smore_net.h"
#include "learn/tsrl_net.h"

namespace tsrl {

const std::map<std::string, LearnerFactory>& LearnerFactories() {
  static const std::map<std::string, LearnerFactory> factories = {
      {"tsrl", [](const Config& c) { return MakeTsrlLearner(c, TsrlVariant::kFactorised); }},
      {"wo-sd", [](const Config& c) { return MakeTsrlLearner(c, TsrlVariant::kSingleStage); }},
      {"deco", MakeDecoLearner},
      {"smore", MakeSmoreLearner},
      {"d2sn", MakeD2snLearner},
      {"dyps", MakeDypsLearner},
  };
  return factories;
}

std::unique_ptr<DispatchLearner> MakeLearner(const LearnedMethod& method, const Config& config) {
  auto it = LearnerFactories().find(method.network);
  if (it == LearnerFactories().end())
    throw RuntimeError("learned method " + method.name + ": no trainable network '" +
                       method.network + "' (learn/learners.cpp)");
  return it->second(config);
}

void ExportModelFolder(DispatchLearner& learner, const RunningMeanStd& norm_uav,
                       const RunningMeanStd& norm_task, const RunningMeanStd& norm_global,
                       ModelCard card, const std::string& dir) {
  WeightFile w;
  learner.ExportWeights(&w);
  ExportNormalizers(norm_uav, norm_task, norm_global, &w);
  w.Save(JoinPath(dir, "policy.bin"));
  card.architecture = learner.Architecture();
  WriteModelCard(dir, card);
}

}  // namespace tsrl
