#pragma once
// DyPS (Wang, Hao et al., KDD 2024; docs/methods.md §5d) as a dispatcher, torch-free. DyPS is
// dynamic parameter sharing: agents act with one of K = 3 role-specific parameter sets, and a
// role policy re-assigns every agent's role from a behaviour embedding of its recent trajectory
// (an LSTM trained to predict the agent's reward). In our world the agents are the UAVs:
//   - every valid UAV, in index order, is one decision of the macro step (as DECO's events);
//     UAV i with role r picks a task or "no sensing" by a pointer:
//       s_i = State_r([u_i ; g]),  k_j = Task_r([z_j ; cost_ij]),  k_0 = fake_r
//       logit_j = <s_i, k_j> / sqrt(E)  over the tasks UAV i may take, and the no-sensing key 0;
//   - in every kRolePeriodMin minutes of the day (a role period) the role policy draws each
//     UAV's role again, when the UAV first decides in the period:
//       h_i = LSTM(UAV i's last PeriodSteps() macro steps of the previous period:
//                  [u_i ; g ; assigned ; gain ; present])
//       role logits = Out(ELU(Mid([ELU(Id[i]) ; ELU(H(h_i))])))
//     (the original re-assigns once per episode from the previous episode's trajectory; our
//     evaluation episodes are independent (day, seed) pairs, so the previous episode is the
//     previous period of the same day; docs/deviations.md, DyPS).
// The role decisions are InnerDecisions: the trainer stores them with their trajectory and
// trains them with the same PPO; the LSTM is trained only by reward prediction
// (learn/dyps_net.h). State_r and Task_r are tanh MLPs E -> E -> E.

#include <memory>
#include <vector>

#include "core/infer/dense.h"
#include "core/infer/dispatch_policy.h"
#include "core/infer/lstm.h"
#include "core/infer/normalizer.h"
#include "core/infer/uav_events.h"
#include "core/util/rng.h"

namespace tsrl {

class WeightFile;

namespace dyps {
inline constexpr int kRoles = 3;
// The widths the learner trains (the original's); the policy reads its own from the weights.
inline constexpr int kEmbed = 128;
inline constexpr int kLstmHidden = 200;
inline constexpr int kRoleEmbed = 16;  // agent-id and behaviour embeddings of the role actor
inline constexpr int kRoleHidden = 8;
inline constexpr int kMaxAgents = 64;  // agent-id embedding rows; UAV i uses row i % 64
inline constexpr double kRolePeriodMin = 60;
// The trajectory length of a folder whose model.yaml has no architecture.period_steps
// (docs/formats.md §8.2, deviations §6.14).
inline constexpr int kUnrecordedPeriodSteps = 12;
// One trajectory step: the UAV's and the global normalised rows, then these three.
inline constexpr int kStepFeatures =
    DispatchObservation::kUavFeatures + DispatchObservation::kGlobalFeatures + 3;
inline constexpr int kStepAssigned = kStepFeatures - 3;  // 1 if the UAV took a task this step
inline constexpr int kStepGain = kStepFeatures - 2;      // that task's coverage gain (its reward)
inline constexpr int kStepPresent = kStepFeatures - 1;   // 0 for the padding before the first step
// The macro steps of one role period, the trajectory the LSTM reads: kRolePeriodMin over a
// macro step of K micro steps (3 at the default K = 5 and 5-minute micro steps, 12 at K = 1).
int PeriodSteps(int micro_steps_per_macro, double micro_step_min);
// Row context: [kind (0 task decision, 1 role decision), role, trajectory period_steps x step].
inline int ContextWidth(int period_steps) { return 2 + period_steps * kStepFeatures; }
}  // namespace dyps

class DypsModel : public DispatchPolicy {
 public:
  // `period_steps`: the trajectory length the network was trained with (dyps::PeriodSteps).
  static DypsModel FromWeights(const WeightFile& weights, int period_steps);

  std::unique_ptr<DispatchPolicy> Clone() const override {
    return std::make_unique<DypsModel>(*this);
  }
  MacroAction Decide(const DispatchObservation& obs, bool greedy, Rng* rng) override;
  double LogProb(const DispatchObservation& obs, MacroAction a) override;
  bool WantsAnother() const override { return events_.More(); }
  // The event's UAV takes the teacher's task when it is the teacher's UAV, and does not sense
  // otherwise; roles are drawn uniformly, so every parameter set learns from SFG.
  MacroAction Imitate(const DispatchObservation& obs, MacroAction teacher) override;

  void Reset(uint64_t episode_seed) override;
  int ContextWidth() const override { return dyps::ContextWidth(period_steps_); }
  int period_steps() const { return period_steps_; }
  void RowContext(MacroAction a, float* out) const override;
  std::vector<InnerDecision> TakeInnerDecisions() override;
  void TakeEpisodeStateFrom(DispatchPolicy& previous) override;
  void SaveState(ByteWriter* out) const override;
  void LoadState(ByteReader* in) override;

  // The role of UAV i (its index modulo kRoles while none is drawn).
  int RoleOf(int uav) const;
  // log pi(role | context) of a role decision's row context, as the learner scores it.
  double RoleLogProb(int uav, const float* context, int role);

 private:
  struct Role {
    Mlp state, task;
    std::vector<float> fake;  // E
  };
  struct RolePolicy {
    std::vector<float> id;  // kMaxAgents x kRoleEmbed
    Mlp behaviour, mid, out;
  };
  // At a macro step's first decision: when a role period begins, the steps so far become the
  // previous period's and every role is to be drawn again; then this step is appended to
  // every UAV's trajectory.
  void BeginMacroStep(const DispatchObservation& obs);
  // UAV i's role for this period, from its previous period's trajectory (an InnerDecision),
  // drawn when it first decides in the period: its inputs are fixed when the period begins, so
  // drawing it later changes nothing but spares the UAVs that never decide.
  void DrawRole(int uav, bool greedy, Rng* rng, bool imitating);
  // UAV i's last period_steps_ steps of the previous period, zero-padded in front, into out
  // (period_steps_ x step).
  void Trajectory(int uav, float* out) const;
  // The role logits of UAV i from its trajectory (period_steps_ x step).
  void RoleLogits(int uav, const float* trajectory, float out[dyps::kRoles]);
  // Keys 0..M of UAV i under role r into logits_: the no-sensing key and the tasks it may take.
  void PointerLogits(const DispatchObservation& obs, int uav, int role);
  void RecordAssignment(const DispatchObservation& obs, int uav, int task);

  ObservationNormalizers norm_;
  NormalizedRows rows_;  // the last observation, normalised
  int embed_ = 0;
  int period_steps_ = dyps::kUnrecordedPeriodSteps;
  std::vector<Role> roles_net_;
  RolePolicy role_policy_;
  Lstm lstm_;
  // The LSTM's state after k steps of padding (k = 0..period_steps_), the same for every UAV:
  // a trajectory runs only over its present steps (in a sparse day most role decisions see
  // one or two).
  std::vector<std::vector<float>> pad_h_, pad_c_;
  UavEvents events_;
  // Episode state: roles (-1 = not drawn yet this period), the current period and each UAV's
  // steps in it and in the previous one.
  std::vector<int> role_;
  std::vector<std::vector<float>> steps_, previous_;
  long period_ = -1;
  Rng rng_;  // the uniform roles of imitation
  std::vector<InnerDecision> inner_;
  // Scratch.
  std::vector<float> in_, logits_, h_, state_;
  std::vector<int> tasks_;
};

}  // namespace tsrl
