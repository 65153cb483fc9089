#include "proto/convert/stored_result.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/formats/result_json.h"
#include "core/formats/reward_model_json.h"
#include "proto/convert/job_spec.h"

namespace crirl::convert {

namespace {

void FillDiagnostics(const CrIrlSummary& s, std::string summary_json, v1::Diagnostics* g) {
  g->set_num_pairs(s.num_pairs);
  g->set_policy_rank(s.eco_q.policy_rank);
  g->set_rank_bound(s.eco_q.rank_bound);
  g->set_eco_q_dimension(s.eco_q.dimension);
  g->set_eco_r_dimension(s.eco_r.dimension);
  for (Eigen::Index i = 0; i < s.eco_q.singular_values.size(); ++i) {
    g->add_singular_values(s.eco_q.singular_values(i));
  }
  g->set_kept(s.selection.kept);
  g->set_flipped(s.selection.flipped);
  g->set_dropped(s.selection.dropped);
  g->set_hessian_trace(s.reward_hessian_trace);
  for (Eigen::Index i = 0; i < s.reward_hessian_eigenvalues.size(); ++i) {
    g->add_hessian_eigenvalues(s.reward_hessian_eigenvalues(i));
  }
  g->set_first_order_residual(s.first_order_residual);
  g->set_gradient_estimate_norm(s.gradient_estimate_norm);
  for (const auto& [phase, seconds] : s.seconds) (*g->mutable_seconds())[phase] = seconds;
  g->set_summary_json(std::move(summary_json));
  g->set_solver(std::string(SolverPathName(s.solver)));
  g->set_hessian_subspace_dimension(s.selection.subspace_dimension);
  if (s.holdout.has_value()) {
    const HoldoutDiagnostic& h = *s.holdout;
    v1::HeldoutDiagnostic* p = g->mutable_holdout();
    p->set_folds(h.folds);
    p->set_available(h.available);
    const auto add = [](const Vector& v, google::protobuf::RepeatedField<double>* out) {
      out->Reserve(static_cast<int>(v.size()));
      for (Eigen::Index i = 0; i < v.size(); ++i) out->Add(v(i));
    };
    add(h.in_sample_gradient, p->mutable_in_sample_gradient());
    add(h.heldout_gradient, p->mutable_heldout_gradient());
    add(h.in_sample_hessian_eigenvalues, p->mutable_in_sample_hessian_eigenvalues());
    add(h.heldout_hessian_eigenvalues, p->mutable_heldout_hessian_eigenvalues());
    p->set_heldout_negative_definite(h.heldout_negative_definite);
    add(h.heldout_step, p->mutable_heldout_step());
    p->set_heldout_step_norm(h.heldout_step_norm);
    p->set_tolerance(h.tolerance);
    p->set_optimum_at_expert(h.optimum_at_expert);
    p->set_verdict(h.verdict);
  }
}

}  // namespace

v1::BootstrapResult ToBootstrapProto(const BootstrapIntervals& b,
                                     const std::vector<int32_t>* pair_state,
                                     const std::vector<int32_t>* pair_action) {
  v1::BootstrapResult out;
  out.set_replicates(b.replicates);
  out.set_level(b.level);
  out.set_seed(b.seed);
  out.set_failed_replicates(b.failed_replicates);
  out.set_stable_sign_fraction(b.stable_sign_fraction);
  const Eigen::Index n = std::min({b.lower.size(), b.upper.size(), b.visited.size()});
  if (pair_state != nullptr && pair_action != nullptr) {
    const size_t pairs = std::min({static_cast<size_t>(n), pair_state->size(), pair_action->size()});
    for (size_t i = 0; i < pairs; ++i) {
      const auto k = static_cast<Eigen::Index>(i);
      v1::BootstrapInterval* p = out.add_pairs();
      p->set_state((*pair_state)[i]);
      p->set_action((*pair_action)[i]);
      p->set_lower(b.lower(k));
      p->set_upper(b.upper(k));
      p->set_visited(b.visited(k));
    }
    return out;
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    out.add_lower(b.lower(k));
    out.add_upper(b.upper(k));
    out.add_visited(b.visited(k));
  }
  return out;
}

BootstrapIntervals FromBootstrapProto(const v1::BootstrapResult& p) {
  BootstrapIntervals b;
  b.replicates = p.replicates();
  b.level = p.level();
  b.seed = p.seed();
  b.failed_replicates = p.failed_replicates();
  b.stable_sign_fraction = p.stable_sign_fraction();
  if (p.pairs_size() > 0) {
    const int n = p.pairs_size();
    b.lower.resize(n);
    b.upper.resize(n);
    b.visited.resize(n);
    for (int i = 0; i < n; ++i) {
      b.lower(i) = p.pairs(i).lower();
      b.upper(i) = p.pairs(i).upper();
      b.visited(i) = p.pairs(i).visited();
    }
    return b;
  }
  const int n = std::min({p.lower_size(), p.upper_size(), p.visited_size()});
  b.lower.resize(n);
  b.upper.resize(n);
  b.visited.resize(n);
  for (int i = 0; i < n; ++i) {
    b.lower(i) = p.lower(i);
    b.upper(i) = p.upper(i);
    b.visited(i) = p.visited(i);
  }
  return b;
}

v1::store::StoredResult ToStoredResult(const std::string& job_id, const CrIrlResult& result) {
  const CrIrlSummary& s = result.summary;
  v1::store::StoredResult out;
  v1::ResultHeader* h = out.mutable_header();
  h->set_job_id(job_id);
  FillDiagnostics(s, formats::SummaryToJson(s).dump(), h->mutable_diagnostics());

  for (Eigen::Index i = 0; i < result.theta.size(); ++i) h->add_theta(result.theta(i));
  const size_t num_pairs = std::min({result.pair_state.size(), result.pair_action.size(),
                                     static_cast<size_t>(result.reward.size())});
  for (size_t j = 0; j < num_pairs; ++j) {
    v1::VisitedReward* v = h->add_visited_rewards();
    v->set_state(result.pair_state[j]);
    v->set_action(result.pair_action[j]);
    v->set_reward(result.reward(static_cast<Eigen::Index>(j)));
  }
  if (result.table.has_value()) {
    const Matrix& t = *result.table;
    h->set_num_states(static_cast<int32_t>(t.rows()));
    h->set_num_actions(static_cast<int32_t>(t.cols()));
    out.mutable_table()->Reserve(static_cast<int>(t.rows()));
    for (Eigen::Index r = 0; r < t.rows(); ++r) {
      v1::FeatureRow* row = out.add_table();
      row->mutable_values()->Reserve(static_cast<int>(t.cols()));
      for (Eigen::Index a = 0; a < t.cols(); ++a) row->add_values(t(r, a));
    }
  } else {
    h->set_num_states(s.num_states);
    h->set_num_actions(s.num_actions);
  }
  if (result.bootstrap.has_value()) {
    *h->mutable_bootstrap() =
        ToBootstrapProto(*result.bootstrap, &result.pair_state, &result.pair_action);
  }
  return out;
}

v1::store::StoredResult ToStoredResult(const std::string& job_id,
                                       const ContinuousCrIrlResult& result) {
  v1::store::StoredResult out;
  v1::ResultHeader* h = out.mutable_header();
  h->set_job_id(job_id);
  FillDiagnostics(result.summary, formats::ContinuousSummaryToJson(result.summary).dump(),
                  h->mutable_diagnostics());
  for (Eigen::Index i = 0; i < result.theta.size(); ++i) h->add_theta(result.theta(i));
  if (result.model.has_value()) {
    const KnnRewardModel& m = *result.model;
    v1::ContinuousRewardModel* c = h->mutable_continuous_model();
    c->set_state_dim(m.state_dim());
    c->set_action_dim(m.action_dim());
    for (Eigen::Index r = 0; r < m.support_states().rows(); ++r) {
      for (Eigen::Index q = 0; q < m.support_states().cols(); ++q)
        c->add_support_states(m.support_states()(r, q));
      for (Eigen::Index q = 0; q < m.support_actions().cols(); ++q)
        c->add_support_actions(m.support_actions()(r, q));
      c->add_values(m.rewards()(r));
    }
    *c->mutable_knn() = FromKnnOptions(m.options());
    if (m.terminal().has_value()) {
      const KnnTerminalRewards& t = *m.terminal();
      v1::TerminalRewards* pt = c->mutable_terminal();
      pt->set_continuing_offset(t.continuing_offset);
      pt->set_absorbing_constant(t.absorbing_constant);
      pt->set_absorbing_replaces_pair_reward(t.absorbing_replaces_pair_reward);
      if (t.other_terminal_constant.has_value()) {
        pt->set_other_terminal_constant(*t.other_terminal_constant);
      }
    }
  }
  if (result.bootstrap.has_value()) {
    *h->mutable_bootstrap() = ToBootstrapProto(*result.bootstrap, nullptr, nullptr);
  }
  return out;
}

absl::StatusOr<KnnRewardModel> ToKnnRewardModel(const v1::ContinuousRewardModel& c) {
  const int64_t n = c.values_size();
  if (c.state_dim() <= 0 || c.action_dim() <= 0 || n == 0 ||
      c.support_states_size() != n * c.state_dim() ||
      c.support_actions_size() != n * c.action_dim()) {
    return absl::DataLossError("stored continuous reward model has inconsistent sizes");
  }
  Matrix states(n, c.state_dim());
  Matrix actions(n, c.action_dim());
  Vector values(n);
  for (int64_t r = 0; r < n; ++r) {
    for (int q = 0; q < c.state_dim(); ++q) states(r, q) = c.support_states(r * c.state_dim() + q);
    for (int q = 0; q < c.action_dim(); ++q)
      actions(r, q) = c.support_actions(r * c.action_dim() + q);
    values(r) = c.values(r);
  }
  auto model = KnnRewardModel::Create(std::move(states), std::move(actions), std::move(values),
                                      ToKnnOptions(c.knn()));
  if (model.ok() && c.has_terminal()) {
    KnnTerminalRewards t{.continuing_offset = c.terminal().continuing_offset(),
                         .absorbing_constant = c.terminal().absorbing_constant(),
                         .absorbing_replaces_pair_reward =
                             c.terminal().absorbing_replaces_pair_reward()};
    if (c.terminal().has_other_terminal_constant()) {
      t.other_terminal_constant = c.terminal().other_terminal_constant();
    }
    model = model->WithTerminal(t);
  }
  if (!model.ok()) {
    return absl::DataLossError(absl::StrCat("stored continuous reward model: ",
                                            model.status().message()));
  }
  return model;
}

}  // namespace crirl::convert
