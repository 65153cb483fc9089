// Linear Programming Apprenticeship Learning (thesis 3.3.3, Alg. 3.2; Syed,
// Bowling and Schapire 2008). Over discounted state-action occupancies
// x(s, a) >= 0 of the (estimated) model:
//
//   maximise_{B, x}  B
//   subject to  sum_a x(s, a) - gamma sum_{s', a'} P(s|s', a') x(s', a') = mu(s)
//                                      for every non-absorbing s  (Bellman flow)
//               sum_{s,a} x(s, a) phi_i(s, a) / c_i - B >= mu_E_i / c_i
//                                      for every feature i
//
// (c_i the feature scale, below), and returns pi(a|s) = x(s, a) / sum_a' x(s, a').
// As in Syed et al., the features are assumed oriented so that the unknown
// reward is a convex combination of them (w in the simplex): then B >= 0
// means pi is at least as good as the expert for every such reward. Features
// of arbitrary sign (ECO-R, PVF) can be given with kBothSigns, which adds -phi_i:
// then -B = max_i |mu_i(x) - mu_E_i| / c_i, the best feature-expectation match.
// The absorbing state carries no flow (it ends the episode; x = 0 there).
#ifndef CRIRL_CORE_BASELINES_LPAL_H_
#define CRIRL_CORE_BASELINES_LPAL_H_

#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/finite/finite_mdp.h"

namespace crirl {

enum class LpalFeatureSigns {
  kAsGiven,    // Syed et al.: dominate every feature (the default)
  kBothSigns,  // phi and -phi: match the expert's feature expectations
};
std::string_view LpalFeatureSignsName(LpalFeatureSigns s);  // "as-given", "both-signs"

enum class LpMethod { kSimplex, kInteriorPoint };

struct LpalOptions {
  LpalFeatureSigns signs = LpalFeatureSigns::kAsGiven;
  // c_i = max_{s,a} |phi_i(s, a)| (features scaled to [-1, 1], as the
  // bounded-feature assumption of Syed et al.), so that the margin compares
  // features of different magnitudes; c_i = 1 when false or for a zero feature.
  bool normalize_features = true;
  LpMethod method = LpMethod::kSimplex;  // GLPK glp_simplex / glp_interior
  // Rows of pi with sum_a x(s, a) <= zero_occupancy * max_s sum_a x(s, a)
  // (states the LP policy never reaches) are uniform.
  double zero_occupancy = 1e-12;
  absl::Status Validate() const;
};

struct LpalSummary {
  LpalFeatureSigns signs = LpalFeatureSigns::kAsGiven;
  LpMethod method = LpMethod::kSimplex;
  int32_t num_variables = 0;           // x columns + B
  int32_t num_flow_constraints = 0;
  int32_t num_feature_constraints = 0;  // F, or 2F with kBothSigns
  int64_t num_nonzeros = 0;
  double margin = 0.0;                  // B* (in units of the scaled features)
  std::string solver_status;            // e.g. "optimal"
  Vector feature_scale;                 // c (F)
  // Worst-case reward weights: the duals of the feature rows, a
  // distribution over them (Syed et al.'s game); with kBothSigns the
  // signed difference of the +phi and -phi weights.
  Vector feature_weights;
  int32_t unreached_states = 0;         // non-absorbing states given a uniform row
  double seconds = 0.0;
};

struct LpalResult {
  Matrix occupancy;            // x, num_states x num_actions (zero at the absorbing state)
  Matrix policy;               // pi_A, rows sum to 1
  Vector feature_expectations;  // mu(x) = sum x(s, a) phi(s, a), unscaled (F)
  LpalSummary summary;
};

// `features` is (num_states * num_actions) x F (row s * |A| + a), F >= 1,
// `expert_features` the expert's mu_E (e.g. EmpiricalFeatureExpectations).
// InvalidArgument for bad sizes/options; FailedPrecondition when the LP is
// infeasible or unbounded (e.g. gamma = 1 with a loop that never ends);
// Internal when GLPK fails otherwise (message names the GLPK code). Known
// limit: with all 360 dense model-free ECO-R features of the Taxi test (both
// signs) glp_simplex fails numerically (GLP_EFAIL) and glp_interior reports
// instability (GLP_EINSTAB); both come back as Internal.
absl::StatusOr<LpalResult> SolveLpal(const FiniteMdp& model, ConstMatrixRef features,
                                     ConstVectorRef expert_features,
                                     const LpalOptions& options = {});

}  // namespace crirl

#endif  // CRIRL_CORE_BASELINES_LPAL_H_
