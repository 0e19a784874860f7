#include "learn/dyps_net.h"

#include <fmt/format.h>

#include <cmath>

#include "core/infer/dyps_model.h"
#include "core/infer/weights.h"
#include "learn/attention.h"
#include "learn/distributions.h"
#include "learn/low_policy.h"
#include "learn/lstm.h"

namespace tsrl {

namespace {

using namespace dyps;
constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;
constexpr int kRewardEmbed = 64;     // Linear((state, action) -> 64) of the reward predictor
constexpr double kRewardLoss = 1.0;  // weight of the reward-prediction loss beside PPO's

// Linear layers with tanh between them (not after the last), exported as "<prefix>.<k>".
struct TanhMlpImpl : torch::nn::Module {
  explicit TanhMlpImpl(const std::vector<int>& widths) {
    for (size_t k = 0; k + 1 < widths.size(); ++k) {
      layers.push_back(
          register_module(fmt::format("l{}", k), torch::nn::Linear(widths[k], widths[k + 1])));
      OrthogonalInit(layers.back(), 5.0 / 3.0);  // the original's tanh gain
    }
  }
  torch::Tensor forward(torch::Tensor x) {
    for (size_t k = 0; k < layers.size(); ++k) {
      x = layers[k](x);
      if (k + 1 < layers.size()) x = torch::tanh(x);
    }
    return x;
  }
  void Export(WeightFile* out, const std::string& prefix) {
    for (size_t k = 0; k < layers.size(); ++k)
      PutLinear(out, prefix + "." + std::to_string(k), layers[k]);
  }
  std::vector<torch::nn::Linear> layers;
};
TORCH_MODULE(TanhMlp);

struct DypsNetImpl : torch::nn::Module {
  DypsNetImpl() {
    for (int r = 0; r < kRoles; ++r) {
      const std::string p = "role" + std::to_string(r);
      state.push_back(register_module(
          p + "_state", TanhMlp(std::vector<int>{kFu + kFg, kEmbed, kEmbed, kEmbed})));
      task.push_back(
          register_module(p + "_task", TanhMlp(std::vector<int>{kFz + 1, kEmbed, kEmbed, kEmbed})));
      fake.push_back(register_parameter(p + "_fake", torch::randn({kEmbed}) * 0.1));
    }
    id = register_module("roles_id", torch::nn::Embedding(kMaxAgents, kRoleEmbed));
    behaviour = register_module("roles_behaviour", torch::nn::Linear(kLstmHidden, kRoleEmbed));
    mid = register_module("roles_mid", torch::nn::Linear(2 * kRoleEmbed, kRoleHidden));
    out = register_module("roles_out", torch::nn::Linear(kRoleHidden, kRoles));
    OrthogonalInit(out, 0.01);
    lstm = register_module("lstm", LstmNet(kStepFeatures, kLstmHidden));
    reward_in = register_module("reward_in", torch::nn::Linear(kStepGain, kRewardEmbed));
    reward_out = register_module("reward_out", torch::nn::Linear(kLstmHidden + kRewardEmbed, 1));
    critic = register_module("critic", TanhMlp(std::vector<int>{kFu + kFz + kFg, 256, 256, 1}));
  }
  // The role actor's logits for agents `uav` [R] with behaviour embeddings h [R, H].
  torch::Tensor RoleLogits(const torch::Tensor& uav, const torch::Tensor& h) {
    auto x = torch::cat({id(uav.remainder(kMaxAgents)), behaviour(h)}, -1);
    return out(torch::elu(mid(torch::elu(x))));
  }
  std::vector<TanhMlp> state, task;
  std::vector<torch::Tensor> fake;
  torch::nn::Embedding id{nullptr};
  torch::nn::Linear behaviour{nullptr}, mid{nullptr}, out{nullptr};
  LstmNet lstm{nullptr};
  torch::nn::Linear reward_in{nullptr}, reward_out{nullptr};
  TanhMlp critic{nullptr};
};
TORCH_MODULE(DypsNet);

class DypsLearner : public DispatchLearner {
 public:
  explicit DypsLearner(int period_steps) : period_steps_(period_steps) {}
  torch::nn::Module& module() override { return *net_; }

  PolicyEval Evaluate(const DispatchBatch& b, const torch::Tensor& uav,
                      const torch::Tensor& key) override {
    const int64_t B = b.uav.size(0), M = b.task.size(1);
    auto rows = torch::arange(B, torch::kInt64);
    const bool has_context =
        b.context.defined() && b.context.size(1) == ContextWidth(period_steps_);
    auto kind = has_context ? b.context.select(1, 0).gt(0.5) : torch::zeros({B}, torch::kBool);
    auto role =
        has_context ? b.context.select(1, 1).to(torch::kInt64) : torch::zeros({B}, torch::kInt64);
    // Task decisions: the deciding UAV's pointer under its role.
    auto s_in = torch::cat({b.uav.index({rows, uav}), b.global}, -1);
    auto t_in = torch::cat({b.task, b.pair_cost.index({rows, uav}).unsqueeze(-1)}, -1);
    std::vector<torch::Tensor> per_role;
    for (int r = 0; r < kRoles; ++r) {
      auto s = net_->state[r]->forward(s_in);               // [B, E]
      auto k = net_->task[r]->forward(t_in);                // [B, M, E]
      auto no_sensing = (s * net_->fake[r]).sum(-1, true);  // [B, 1]
      auto tasks = torch::einsum("be,bme->bm", {s, k});     // [B, M]
      per_role.push_back(torch::cat({no_sensing, tasks}, -1) / std::sqrt(double(kEmbed)));
    }
    auto logits = torch::stack(per_role, 1).index({rows, role});  // [B, M + 1]
    auto mask = b.pair_mask.index({rows, uav}).clone();           // [B, M + 1]
    mask.select(1, 0).fill_(true);  // "no sensing" is always allowed (role rows included)
    MaskedCategorical decision(logits, mask);
    PolicyEval e;
    e.logp = decision.LogProb(key.clamp(0, M));
    e.entropy = decision.Entropy();
    e.value = Values(b);
    // Role decisions: the role actor on the trajectory's embedding (not trained by PPO: the
    // LSTM learns from reward prediction alone, as in the original).
    auto role_rows = kind.nonzero().squeeze(1);
    if (role_rows.numel() > 0) {
      auto trajectory = b.context.index_select(0, role_rows)
                            .narrow(1, 2, period_steps_ * kStepFeatures)
                            .view({-1, period_steps_, kStepFeatures});
      auto hidden = net_->lstm->forward(trajectory);  // [R, T, H]
      MaskedCategorical roles(
          net_->RoleLogits(uav.index_select(0, role_rows), hidden.select(1, -1).detach()),
          torch::ones({role_rows.size(0), kRoles}, torch::kBool));
      e.logp = e.logp.index_put({role_rows}, roles.LogProb(key.index_select(0, role_rows)));
      e.entropy = e.entropy.index_put({role_rows}, roles.Entropy());
      e.aux_loss = kRewardLoss * RewardPredictionLoss(trajectory, hidden);
    }
    return e;
  }

  torch::Tensor Values(const DispatchBatch& b) override {
    auto in = torch::cat({b.uav.mean(1), MaskedMean(b.task, b.task_mask), b.global}, -1);
    return net_->critic->forward(in).squeeze(-1);
  }

  void ExportWeights(WeightFile* out) override {
    for (int r = 0; r < kRoles; ++r) {
      const std::string p = "role" + std::to_string(r);
      net_->state[r]->Export(out, p + ".state");
      net_->task[r]->Export(out, p + ".task");
      PutVector(out, p + ".fake", net_->fake[r]);
    }
    auto id = net_->id->weight.detach().contiguous();
    out->Put("roles.id", {kMaxAgents, kRoleEmbed},
             std::vector<float>(id.data_ptr<float>(), id.data_ptr<float>() + id.numel()));
    PutLinear(out, "roles.behaviour.0", net_->behaviour);
    PutLinear(out, "roles.mid.0", net_->mid);
    PutLinear(out, "roles.out.0", net_->out);
    net_->lstm->Export(out, "lstm");
  }

  std::map<std::string, int> Architecture() const override {
    return {{"embed", kEmbed},
            {"lstm_hidden", kLstmHidden},
            {"roles", kRoles},
            {"period_steps", period_steps_}};
  }

 private:
  // Self-supervised behaviour features: from the hidden state before step t and step t's
  // (state, action), predict step t's reward (the coverage gain the UAV took), over the steps
  // that are present.
  torch::Tensor RewardPredictionLoss(const torch::Tensor& trajectory, const torch::Tensor& hidden) {
    auto before = torch::cat(
        {torch::zeros_like(hidden.narrow(1, 0, 1)), hidden.narrow(1, 0, period_steps_ - 1)}, 1);
    auto state_action = torch::relu(net_->reward_in(trajectory.narrow(2, 0, kStepGain)));
    auto predicted = net_->reward_out(torch::cat({before, state_action}, -1)).squeeze(-1);
    auto target = trajectory.select(2, kStepGain);
    auto present = trajectory.select(2, kStepPresent);
    return ((predicted - target).pow(2) * present).sum() / present.sum().clamp_min(1.0);
  }

  int period_steps_;  // the trajectory's length (dyps::PeriodSteps)
  DypsNet net_;
};

}  // namespace

std::unique_ptr<DispatchLearner> MakeDypsLearner(const Config& config) {
  return std::make_unique<DypsLearner>(PeriodSteps(config.sim.K, config.sim.micro_step_min));
}

}  // namespace tsrl
