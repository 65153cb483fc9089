#include "core/formats/result_json.h"

#include <algorithm>

#include <cmath>
#include <fstream>
#include <vector>

#include "core/formats/json_values.h"

namespace crirl::formats {

nlohmann::json SummaryToJson(const CrIrlSummary& s) {
  nlohmann::json j;
  j["data"] = {{"num_episodes", s.num_episodes},
               {"num_steps", s.num_steps},
               {"num_pairs", s.num_pairs},
               {"num_visited_states", s.num_visited_states},
               {"num_fully_visited_states", s.num_fully_visited_states},
               {"num_states", s.num_states},
               {"num_actions", s.num_actions}};
  j["policy"] = {{"model", "eps-boltzmann"},
                 {"eps", s.eps},
                 {"num_params", s.num_params},
                 {"num_active_params", s.num_active_params},
                 {"theta_given", s.theta_given}};
  if (s.bc.has_value()) {
    j["bc"] = {{"objective", s.bc->objective},
               {"mean_log_likelihood", s.bc->mean_log_likelihood},
               {"mean_taken_probability", s.bc->mean_taken_probability},
               {"gradient_norm", s.bc->gradient_norm},
               {"theta_norm", s.bc->theta_norm},
               {"iterations", s.bc->iterations},
               {"converged", s.bc->converged}};
  }
  j["occupancy"] = std::string(OccupancyEstimatorName(s.occupancy));
  j["eco_q"] = {{"policy_rank", s.eco_q.policy_rank},
                {"rank_bound", s.eco_q.rank_bound},
                {"dimension", s.eco_q.dimension},
                {"relative_tolerance", s.eco_q.relative_tolerance},
                {"absolute_threshold", s.eco_q.absolute_threshold},
                {"spectrum_gap", std::isfinite(s.eco_q.spectrum_gap)
                                     ? nlohmann::json(s.eco_q.spectrum_gap)
                                     : nlohmann::json(nullptr)},
                {"singular_values", VectorToJson(s.eco_q.singular_values)}};
  j["eco_r"] = {{"mode", std::string(EcoRModeName(s.eco_r.mode))},
                {"input_dimension", s.eco_r.input_dimension},
                {"dimension", s.eco_r.dimension},
                {"relative_tolerance", s.eco_r.relative_tolerance},
                {"absolute_threshold", s.eco_r.absolute_threshold},
                {"pairs_without_transitions", s.eco_r.pairs_without_transitions}};
  j["solver"] = std::string(SolverPathName(s.solver));
  if (s.projector.has_value()) {
    const EcoRProjectorSummary& p = *s.projector;
    j["projector"] = {{"score_rank", p.score_rank},
                      {"num_classes", p.num_classes},
                      {"num_closed_classes", p.num_closed_classes},
                      {"num_transient_pairs", p.num_transient_pairs},
                      {"intersection_dropped", p.intersection_dropped},
                      {"complement_dimension", p.complement_dimension},
                      {"dimension", p.dimension},
                      {"closed_class_tolerance", p.closed_class_tolerance},
                      {"max_closed_row_deficit", p.max_closed_row_deficit},
                      {"min_transient_row_deficit", p.min_transient_row_deficit},
                      {"pruned_entries", p.pruned_entries},
                      {"solve_residual", p.solve_residual},
                      {"seconds", p.seconds}};
  }
  j["hessian"] = {{"episodes", s.hessian_episodes}, {"cached", s.hessian_cached},
                  {"baseline", "scalar-optimal"}};
  j["selection"] = {{"criterion", std::string(CriterionName(s.selection.criterion))},
                    {"definiteness_ratio", s.selection.definiteness_ratio},
                    {"num_features", s.selection.num_features},
                    {"kept", s.selection.kept},
                    {"flipped", s.selection.flipped},
                    {"dropped", s.selection.dropped},
                    {"basis", s.selection.basis},
                    {"weights", VectorToJson(s.selection.weights)},
                    {"path", s.selection.path},
                    {"subspace_dimension", s.selection.subspace_dimension}};
  if (s.selection.sdp.has_value()) {
    const SdpSummary& d = *s.selection.sdp;
    j["selection"]["sdp"] = {{"criterion", std::string(SdpCriterionName(d.criterion))},
                             {"epsilon", d.epsilon},
                             {"num_weights", d.num_weights},
                             {"matrix_size", d.matrix_size},
                             {"blocked_dimension", d.blocked_dimension},
                             {"hessian_map_rank", d.hessian_map_rank},
                             {"converged", d.converged},
                             {"termination", d.termination},
                             {"iterations", d.iterations},
                             {"objective", d.objective},
                             {"trace", d.trace},
                             {"max_eigenvalue", d.max_eigenvalue},
                             {"relative_gap", d.relative_gap},
                             {"seconds", d.seconds}};
  }
  j["reward_diagnostics"] = {
      {"hessian_trace", s.reward_hessian_trace},
      {"hessian_max_eigenvalue", s.reward_hessian_eigenvalues.size()
                                     ? s.reward_hessian_eigenvalues.maxCoeff() : 0.0},
      {"hessian_min_eigenvalue", s.reward_hessian_eigenvalues.size()
                                     ? s.reward_hessian_eigenvalues.minCoeff() : 0.0},
      {"hessian_eigenvalues", VectorToJson(s.reward_hessian_eigenvalues)},
      {"first_order_residual", s.first_order_residual},
      {"gradient_estimate_norm", s.gradient_estimate_norm}};
  if (s.completion.has_value()) {
    j["completion"] = {{"penalty", s.completion->penalty},
                       {"shift", s.completion->shift},
                       {"absorbing_state", s.completion->absorbing_state},
                       {"num_unvisited", s.completion->num_unvisited}};
  }
  if (s.generalization.has_value()) {
    const GeneralizationSummary& g = *s.generalization;
    j["generalization"] = {{"method", std::string(GeneralizationName(g.method))},
                           {"basis_size", g.basis_size},
                           {"basis_width", g.basis_width},
                           {"constraint_rank", g.constraint_rank},
                           {"dimension", g.dimension},
                           {"extension_state_bandwidth", g.extension_state_bandwidth},
                           {"extension_action_bandwidth", g.extension_action_bandwidth}};
  }
  if (s.holdout.has_value()) {
    const HoldoutDiagnostic& h = *s.holdout;
    j["holdout"] = {
        {"folds", h.folds},
        {"available", h.available},
        {"in_sample_gradient", VectorToJson(h.in_sample_gradient)},
        {"heldout_gradient", VectorToJson(h.heldout_gradient)},
        {"in_sample_hessian_eigenvalues", VectorToJson(h.in_sample_hessian_eigenvalues)},
        {"heldout_hessian_eigenvalues", VectorToJson(h.heldout_hessian_eigenvalues)},
        {"heldout_negative_definite", h.heldout_negative_definite},
        {"heldout_step", VectorToJson(h.heldout_step)},
        {"heldout_step_norm", std::isfinite(h.heldout_step_norm)
                                  ? nlohmann::json(h.heldout_step_norm)
                                  : nlohmann::json(nullptr)},
        {"tolerance", h.tolerance},
        {"optimum_at_expert", h.optimum_at_expert},
        {"verdict", h.verdict}};
  }
  j["seconds"] = s.seconds;
  return j;
}

nlohmann::json BootstrapToJson(const BootstrapIntervals& b,
                               const std::vector<int32_t>* pair_state,
                               const std::vector<int32_t>* pair_action) {
  auto number = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  nlohmann::json j;
  j["replicates"] = b.replicates;
  j["level"] = b.level;
  j["seed"] = b.seed;
  j["failed_replicates"] = b.failed_replicates;
  j["stable_sign_fraction"] = number(b.stable_sign_fraction);
  nlohmann::json points = nlohmann::json::array();
  const bool finite = pair_state != nullptr && pair_action != nullptr;
  size_t n = static_cast<size_t>(std::min({b.lower.size(), b.upper.size(), b.visited.size()}));
  if (finite) n = std::min({n, pair_state->size(), pair_action->size()});
  for (size_t i = 0; i < n; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    nlohmann::json p;
    if (finite) {
      p["state"] = (*pair_state)[i];
      p["action"] = (*pair_action)[i];
    }
    p["lower"] = number(b.lower(k));
    p["upper"] = number(b.upper(k));
    p["visited"] = number(b.visited(k));
    points.push_back(std::move(p));
  }
  j[finite ? "pairs" : "support"] = std::move(points);
  return j;
}

nlohmann::json FiniteResultToJson(const FiniteResultDocument& d) {
  nlohmann::json j;
  j["format"] = "crirl.finite_result.v1";
  if (!d.job_id.empty()) j["job_id"] = d.job_id;
  j["summary"] = d.summary;
  j["theta"] = VectorToJson(d.theta);
  nlohmann::json pairs = nlohmann::json::array();
  const size_t n = std::min({d.pair_state.size(), d.pair_action.size(),
                             static_cast<size_t>(d.pair_reward.size())});
  for (size_t i = 0; i < n; ++i) {
    const double r = d.pair_reward(static_cast<Eigen::Index>(i));
    pairs.push_back({{"state", d.pair_state[i]},
                     {"action", d.pair_action[i]},
                     {"reward", std::isfinite(r) ? nlohmann::json(r) : nlohmann::json(nullptr)}});
  }
  j["visited_rewards"] = std::move(pairs);
  if (d.table != nullptr && d.table->size() > 0) {
    nlohmann::json rows = nlohmann::json::array();
    for (Eigen::Index s = 0; s < d.table->rows(); ++s) {
      rows.push_back(VectorToJson(d.table->row(s).transpose()));
    }
    j["reward_table"] = std::move(rows);
  }
  if (d.bootstrap != nullptr) {
    j["bootstrap"] = BootstrapToJson(*d.bootstrap, &d.pair_state, &d.pair_action);
  }
  return j;
}

nlohmann::json ResultToJson(const CrIrlResult& r) {
  FiniteResultDocument d;
  d.summary = SummaryToJson(r.summary);
  d.theta = r.theta;
  d.pair_state = r.pair_state;
  d.pair_action = r.pair_action;
  d.pair_reward = r.reward;
  if (r.table.has_value()) d.table = &*r.table;
  if (r.bootstrap.has_value()) d.bootstrap = &*r.bootstrap;
  return FiniteResultToJson(d);
}

absl::Status WriteResultJson(const CrIrlResult& result, const std::string& path) {
  std::ofstream out(path);
  if (!out) return absl::NotFoundError("cannot create " + path);
  out << ResultToJson(result).dump(2) << "\n";
  if (!out) return absl::InternalError("write failed: " + path);
  return absl::OkStatus();
}

}  // namespace crirl::formats
