#include "core/infer/dyps_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/infer/choice.h"
#include "core/infer/pair_features.h"
#include "core/infer/weights.h"
#include "core/util/error.h"

namespace tsrl {

namespace {

using namespace dyps;
constexpr int kFu = DispatchObservation::kUavFeatures;
constexpr int kFz = DispatchObservation::kTaskFeatures;
constexpr int kFg = DispatchObservation::kGlobalFeatures;
constexpr long kNoPeriod = std::numeric_limits<long>::min();

float Elu(float x) { return x > 0 ? x : std::expm1(x); }

void EluInPlace(float* x, int n) {
  for (int k = 0; k < n; ++k) x[k] = Elu(x[k]);
}

}  // namespace

int dyps::PeriodSteps(int micro_steps_per_macro, double micro_step_min) {
  const double macro_min = micro_steps_per_macro * micro_step_min;
  return std::max(1, static_cast<int>(std::ceil(kRolePeriodMin / macro_min - 1e-9)));
}

DypsModel DypsModel::FromWeights(const WeightFile& w, int period_steps) {
  if (period_steps < 1)
    throw UsageError("DyPS: architecture.period_steps must be at least 1, not " +
                     std::to_string(period_steps));
  DypsModel d;
  d.period_steps_ = period_steps;
  d.norm_ = ObservationNormalizers::Load(w);
  for (int r = 0; r < kRoles; ++r) {
    const std::string p = "role" + std::to_string(r);
    Role role;
    role.state = Mlp::FromWeights(w, p + ".state", Activation::kTanh);
    role.task = Mlp::FromWeights(w, p + ".task", Activation::kTanh);
    if (r == 0) d.embed_ = role.state.out();
    role.fake = w.Get(p + ".fake", {d.embed_}).data;
    if (role.state.in() != kFu + kFg || role.state.out() != d.embed_ || role.task.in() != kFz + 1 ||
        role.task.out() != d.embed_)
      throw UsageError(p +
                       ": the DyPS pointers' widths do not match (inputs [u; g] and [z; cost], "
                       "one embedding width)");
    d.roles_net_.push_back(std::move(role));
  }
  d.lstm_ = Lstm::FromWeights(w, "lstm");
  const int hidden = d.lstm_.hidden();
  if (d.lstm_.input() != kStepFeatures)
    throw UsageError("lstm: the DyPS trajectory encoder's input is not " +
                     std::to_string(kStepFeatures) + " wide");
  d.role_policy_.id = w.Get("roles.id", {kMaxAgents, kRoleEmbed}).data;
  d.role_policy_.behaviour = Mlp::FromWeights(w, "roles.behaviour", Activation::kNone);
  d.role_policy_.mid = Mlp::FromWeights(w, "roles.mid", Activation::kNone);
  d.role_policy_.out = Mlp::FromWeights(w, "roles.out", Activation::kNone);
  if (d.role_policy_.behaviour.in() != hidden || d.role_policy_.behaviour.out() != kRoleEmbed ||
      d.role_policy_.mid.in() != 2 * kRoleEmbed || d.role_policy_.out.out() != kRoles)
    throw UsageError("roles: the DyPS role actor's widths do not match the LSTM's");
  const std::vector<float> padding(kStepFeatures, 0.f);
  d.pad_h_.assign(d.period_steps_ + 1, std::vector<float>(hidden, 0.f));
  d.pad_c_ = d.pad_h_;
  for (int k = 1; k <= d.period_steps_; ++k)
    d.lstm_.RunFrom(d.pad_h_[k - 1].data(), d.pad_c_[k - 1].data(), padding.data(), 1,
                    d.pad_h_[k].data(), d.pad_c_[k].data());
  d.period_ = kNoPeriod;
  return d;
}

void DypsModel::Reset(uint64_t episode_seed) {
  role_.clear();
  steps_.clear();
  previous_.clear();
  inner_.clear();
  period_ = kNoPeriod;
  rng_.Seed(DeriveSeed(episode_seed, {HashString("dyps-roles")}));
}

int DypsModel::RoleOf(int uav) const {
  const int role = uav < static_cast<int>(role_.size()) ? role_[uav] : -1;
  return role >= 0 ? role : uav % kRoles;
}

void DypsModel::RowContext(MacroAction a, float* out) const {
  std::fill_n(out, ContextWidth(), 0.f);
  out[1] = static_cast<float>(RoleOf(a.uav));
}

std::vector<InnerDecision> DypsModel::TakeInnerDecisions() {
  std::vector<InnerDecision> out;
  out.swap(inner_);
  return out;
}

void DypsModel::TakeEpisodeStateFrom(DispatchPolicy& previous) {
  auto* p = dynamic_cast<DypsModel*>(&previous);
  if (!p) throw std::logic_error("DyPS can only continue a DyPS policy's episode");
  role_ = std::move(p->role_);
  steps_ = std::move(p->steps_);
  previous_ = std::move(p->previous_);
  period_ = p->period_;
  events_ = p->events_;
  rng_ = p->rng_;
}

void DypsModel::SaveState(ByteWriter* out) const {
  out->PutVector(role_);
  out->Put<int64_t>(period_);
  for (const auto& steps : steps_) out->PutVector(steps);
  for (const auto& steps : previous_) out->PutVector(steps);
  out->Put(rng_.state());
}

void DypsModel::LoadState(ByteReader* in) {
  role_ = in->GetVector<int>();
  period_ = static_cast<long>(in->Get<int64_t>());
  steps_.assign(role_.size(), {});
  for (auto& steps : steps_) steps = in->GetVector<float>();
  previous_.assign(role_.size(), {});
  for (auto& steps : previous_) steps = in->GetVector<float>();
  rng_.set_state(in->Get<Rng::State>());
}

void DypsModel::Trajectory(int uav, float* out) const {
  std::fill_n(out, period_steps_ * kStepFeatures, 0.f);
  const std::vector<float>& s = previous_[uav];
  const int have = static_cast<int>(s.size() / kStepFeatures);
  const int used = std::min(have, period_steps_);
  std::copy(s.end() - size_t(used) * kStepFeatures, s.end(),
            out + size_t(period_steps_ - used) * kStepFeatures);
}

void DypsModel::RoleLogits(int uav, const float* trajectory, float out[kRoles]) {
  const int hidden = lstm_.hidden();
  // The leading padding (all-zero steps) is skipped: the state after it is pad_h_/pad_c_.
  int pad = 0;
  auto zero = [](float v) { return v == 0.f; };
  while (pad < period_steps_ && std::all_of(trajectory + size_t(pad) * kStepFeatures,
                                            trajectory + size_t(pad + 1) * kStepFeatures, zero))
    ++pad;
  h_.resize(hidden);
  lstm_.RunFrom(pad_h_[pad].data(), pad_c_[pad].data(), trajectory + size_t(pad) * kStepFeatures,
                period_steps_ - pad, h_.data());
  // [ELU(Id[i]) ; ELU(H(h_i))] -> ELU(Mid) -> Out
  float x[2 * kRoleEmbed], mid[kRoleHidden];
  std::copy_n(&role_policy_.id[size_t(uav % kMaxAgents) * kRoleEmbed], kRoleEmbed, x);
  std::copy_n(role_policy_.behaviour.Forward(h_.data(), 1), kRoleEmbed, x + kRoleEmbed);
  EluInPlace(x, 2 * kRoleEmbed);
  std::copy_n(role_policy_.mid.Forward(x, 1), kRoleHidden, mid);
  EluInPlace(mid, kRoleHidden);
  std::copy_n(role_policy_.out.Forward(mid, 1), kRoles, out);
}

double DypsModel::RoleLogProb(int uav, const float* context, int role) {
  float logits[kRoles];
  RoleLogits(uav, context + 2, logits);
  std::vector<double> p;
  SoftmaxOf(logits, kRoles, &p);
  return std::log(p[role]);
}

void DypsModel::DrawRole(int i, bool greedy, Rng* rng, bool imitating) {
  InnerDecision d;
  d.uav = i;
  d.context.assign(ContextWidth(), 0.f);
  d.context[0] = 1;
  Trajectory(i, &d.context[2]);
  if (imitating) {
    d.key = static_cast<int>(rng_.UniformInt(kRoles));
  } else {
    float logits[kRoles];
    RoleLogits(i, &d.context[2], logits);
    d.key = ChooseIndex(logits, kRoles, greedy, rng);
  }
  d.context[1] = static_cast<float>(d.key);
  role_[i] = d.key;
  if (!imitating) inner_.push_back(std::move(d));
}

void DypsModel::BeginMacroStep(const DispatchObservation& obs) {
  const int n = obs.num_uavs;
  if (static_cast<int>(role_.size()) != n) {
    role_.assign(n, -1);
    steps_.assign(n, {});
    previous_.assign(n, {});
    period_ = kNoPeriod;
  }
  const long period = static_cast<long>(std::floor(obs.time_min / kRolePeriodMin));
  if (period != period_) {  // a new role period: the roles are drawn again from the last one
    previous_.swap(steps_);
    for (auto& steps : steps_) steps.clear();
    std::fill(role_.begin(), role_.end(), -1);
    period_ = period;
  }
  for (int i = 0; i < n; ++i) {
    std::vector<float>& s = steps_[i];
    s.insert(s.end(), &rows_.uav[size_t(i) * kFu], &rows_.uav[size_t(i + 1) * kFu]);
    s.insert(s.end(), rows_.global.begin(), rows_.global.end());
    s.insert(s.end(), {0.f, 0.f, 1.f});  // assigned, gain, present
  }
}

void DypsModel::RecordAssignment(const DispatchObservation& obs, int uav, int task) {
  if (task == MacroAction::kNoTask || steps_.empty()) return;
  float* step = &steps_[uav][steps_[uav].size() - kStepFeatures];
  step[kStepAssigned] = 1;
  step[kStepGain] = obs.task[size_t(task) * kFz + task_col::kCoverageGain];
}

void DypsModel::PointerLogits(const DispatchObservation& obs, int i, int r) {
  const int m = obs.num_tasks;
  Role& role = roles_net_[r];
  in_.resize(kFu + kFg);
  std::copy_n(&rows_.uav[size_t(i) * kFu], kFu, in_.begin());
  std::copy(rows_.global.begin(), rows_.global.end(), in_.begin() + kFu);
  const float* sp = role.state.Forward(in_.data(), 1);
  state_.assign(sp, sp + embed_);
  std::vector<int>& tasks = tasks_;
  tasks.clear();
  for (int j = 0; j < m; ++j)
    if (obs.PairValid(i, j)) tasks.push_back(j);
  in_.resize(tasks.size() * (kFz + 1));
  for (size_t t = 0; t < tasks.size(); ++t) {
    const int j = tasks[t];
    std::copy_n(&rows_.task[size_t(j) * kFz], kFz, &in_[t * (kFz + 1)]);
    in_[t * (kFz + 1) + kFz] = PairCost(obs, i, j);
  }
  const float* k = role.task.Forward(in_.data(), static_cast<int>(tasks.size()));
  const float scale = 1.f / std::sqrt(static_cast<float>(embed_));
  auto dot = [&](const float* key) {
    float acc = 0;
    for (int e = 0; e < embed_; ++e) acc += state_[e] * key[e];
    return acc * scale;
  };
  logits_.assign(m + 1, kMaskedLogitF);
  logits_[0] = dot(role.fake.data());
  for (size_t t = 0; t < tasks.size(); ++t) logits_[tasks[t] + 1] = dot(k + size_t(t) * embed_);
}

MacroAction DypsModel::Decide(const DispatchObservation& obs, bool greedy, Rng* rng) {
  inner_.clear();  // only the last Decide's are kept (eval never takes them)
  norm_.Apply(obs, &rows_);
  if (obs.decision == 0) BeginMacroStep(obs);
  const int i = events_.Next(obs);
  if (i < 0) return MacroAction::Stop();
  if (role_[i] < 0) DrawRole(i, greedy, rng, /*imitating=*/false);
  PointerLogits(obs, i, role_[i]);
  const int key = ChooseIndex(logits_.data(), obs.num_tasks + 1, greedy, rng);
  RecordAssignment(obs, i, key - 1);
  return {i, key - 1};
}

MacroAction DypsModel::Imitate(const DispatchObservation& obs, MacroAction teacher) {
  norm_.Apply(obs, &rows_);
  if (obs.decision == 0) BeginMacroStep(obs);
  const int i = events_.Next(obs);
  if (i < 0) return MacroAction::Stop();
  if (role_[i] < 0) DrawRole(i, /*greedy=*/true, nullptr, /*imitating=*/true);
  const int task = teacher.uav == i ? teacher.task : MacroAction::kNoTask;
  RecordAssignment(obs, i, task);
  return {i, task};
}

double DypsModel::LogProb(const DispatchObservation& obs, MacroAction a) {
  norm_.Apply(obs, &rows_);
  PointerLogits(obs, a.uav, RoleOf(a.uav));
  std::vector<double> p;
  SoftmaxOf(logits_.data(), obs.num_tasks + 1, &p);
  return std::log(p[a.task + 1]);
}

}  // namespace tsrl
