#include "core/baselines/lpal.h"

#include <glpk.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl {
namespace {

// Owns a glp_prob and restores GLPK's terminal-output switch on exit, so the
// solver stays silent without changing the setting for other callers.
class GlpkProblem {
 public:
  GlpkProblem() : previous_term_out_(glp_term_out(GLP_OFF)), lp_(glp_create_prob()) {}
  ~GlpkProblem() {
    glp_delete_prob(lp_);
    glp_term_out(previous_term_out_);
  }
  GlpkProblem(const GlpkProblem&) = delete;
  GlpkProblem& operator=(const GlpkProblem&) = delete;
  glp_prob* get() const { return lp_; }

 private:
  int previous_term_out_;
  glp_prob* lp_;
};

std::string StatusName(int status) {
  switch (status) {
    case GLP_OPT: return "optimal";
    case GLP_FEAS: return "feasible";
    case GLP_INFEAS: return "infeasible";
    case GLP_NOFEAS: return "no feasible solution";
    case GLP_UNBND: return "unbounded";
    case GLP_UNDEF: return "undefined";
    default: return absl::StrCat("status ", status);
  }
}

}  // namespace

std::string_view LpalFeatureSignsName(LpalFeatureSigns s) {
  return s == LpalFeatureSigns::kBothSigns ? "both-signs" : "as-given";
}

absl::Status LpalOptions::Validate() const {
  if (!(zero_occupancy >= 0.0 && zero_occupancy < 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("zero_occupancy: ", zero_occupancy, " is outside [0, 1)"));
  }
  return absl::OkStatus();
}

absl::StatusOr<LpalResult> SolveLpal(const FiniteMdp& model, ConstMatrixRef features,
                                     ConstVectorRef expert_features,
                                     const LpalOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CRIRL_RETURN_IF_ERROR(options.Validate());
  CRIRL_RETURN_IF_ERROR(model.Validate());
  const int32_t ns = model.num_states, na = model.num_actions;
  const int64_t num_pairs = static_cast<int64_t>(ns) * na;
  const Eigen::Index nf = features.cols();
  if (features.rows() != num_pairs || nf == 0 || !features.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "features: ", features.rows(), " x ", nf, " (or non-finite), expected ", num_pairs,
        " rows (num_states * num_actions) and at least one column"));
  }
  if (expert_features.size() != nf || !expert_features.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat("expert_features: ", expert_features.size(),
                                                   " entries (or non-finite), expected ", nf));
  }
  const int32_t absorbing = model.absorbing_state;

  LpalResult result;
  LpalSummary& sum = result.summary;
  sum.signs = options.signs;
  sum.method = options.method;
  sum.feature_scale = Vector::Ones(nf);
  if (options.normalize_features) {
    for (Eigen::Index i = 0; i < nf; ++i) {
      const double c = features.col(i).cwiseAbs().maxCoeff();
      if (c > 0.0) sum.feature_scale(i) = c;
    }
  }

  // Columns: x(s, a) for non-absorbing s (1-based GLPK indices), then B.
  std::vector<int32_t> col_of_state(ns, -1);  // first column of state s
  std::vector<int32_t> row_of_state(ns, -1);
  int32_t num_x = 0, num_flow = 0;
  for (int32_t s = 0; s < ns; ++s) {
    if (s == absorbing) continue;
    col_of_state[s] = 1 + num_x;
    num_x += na;
    row_of_state[s] = 1 + num_flow++;
  }
  const int32_t col_b = num_x + 1;
  const int32_t signs = options.signs == LpalFeatureSigns::kBothSigns ? 2 : 1;
  const int32_t num_feature_rows = static_cast<int32_t>(nf) * signs;
  sum.num_variables = col_b;
  sum.num_flow_constraints = num_flow;
  sum.num_feature_constraints = num_feature_rows;

  GlpkProblem problem;
  glp_prob* lp = problem.get();
  glp_set_obj_dir(lp, GLP_MAX);
  glp_add_rows(lp, num_flow + num_feature_rows);
  glp_add_cols(lp, col_b);
  for (int32_t c = 1; c <= num_x; ++c) glp_set_col_bnds(lp, c, GLP_LO, 0.0, 0.0);
  glp_set_col_bnds(lp, col_b, GLP_FR, 0.0, 0.0);
  glp_set_obj_coef(lp, col_b, 1.0);
  for (int32_t s = 0; s < ns; ++s) {
    if (row_of_state[s] > 0) glp_set_row_bnds(lp, row_of_state[s], GLP_FX, model.initial(s), model.initial(s));
  }
  for (Eigen::Index i = 0; i < nf; ++i) {
    for (int32_t k = 0; k < signs; ++k) {
      const double sign = k == 0 ? 1.0 : -1.0;
      const int32_t row = num_flow + 1 + static_cast<int32_t>(i) * signs + k;
      const double rhs = sign * expert_features(i) / sum.feature_scale(i);
      glp_set_row_bnds(lp, row, GLP_LO, rhs, 0.0);
    }
  }

  std::vector<int> ia{0}, ja{0};
  std::vector<double> ar{0.0};
  for (int32_t s = 0; s < ns; ++s) {
    if (s == absorbing) continue;
    for (int32_t a = 0; a < na; ++a) {
      const int32_t col = col_of_state[s] + a;
      const int64_t pair = static_cast<int64_t>(s) * na + a;
      // Flow coefficients of this column; successors may repeat s (self-loops).
      std::map<int32_t, double> flow{{row_of_state[s], 1.0}};
      for (const auto& [sp, p] : model.transitions[pair]) {
        if (sp != absorbing && p > 0.0) flow[row_of_state[sp]] -= model.gamma * p;
      }
      for (const auto& [row, v] : flow) {
        if (v == 0.0) continue;
        ia.push_back(row);
        ja.push_back(col);
        ar.push_back(v);
      }
      for (Eigen::Index i = 0; i < nf; ++i) {
        const double v = features(pair, i) / sum.feature_scale(i);
        if (v == 0.0) continue;
        for (int32_t k = 0; k < signs; ++k) {
          ia.push_back(num_flow + 1 + static_cast<int32_t>(i) * signs + k);
          ja.push_back(col);
          ar.push_back(k == 0 ? v : -v);
        }
      }
    }
  }
  for (int32_t r = 0; r < num_feature_rows; ++r) {
    ia.push_back(num_flow + 1 + r);
    ja.push_back(col_b);
    ar.push_back(-1.0);
  }
  sum.num_nonzeros = static_cast<int64_t>(ar.size()) - 1;
  glp_load_matrix(lp, static_cast<int>(sum.num_nonzeros), ia.data(), ja.data(), ar.data());

  int status = 0;
  if (options.method == LpMethod::kSimplex) {
    glp_smcp parm;
    glp_init_smcp(&parm);
    parm.msg_lev = GLP_MSG_OFF;
    parm.presolve = GLP_ON;
    // Equilibrate: dense feature rows next to the sparse flow rows.
    glp_scale_prob(lp, GLP_SF_AUTO);
    const int code = glp_simplex(lp, &parm);
    if (code == GLP_ENOPFS) {
      return absl::FailedPreconditionError(
          "lpal: the flow and feature constraints are infeasible (GLPK presolver)");
    }
    if (code == GLP_ENODFS) {
      return absl::FailedPreconditionError(
          "lpal: the LP is unbounded (with gamma = 1 some loop never reaches the absorbing "
          "state)");
    }
    if (code != 0) return absl::InternalError(absl::StrCat("lpal: glp_simplex returned ", code));
    status = glp_get_status(lp);
  } else {
    glp_iptcp parm;
    glp_init_iptcp(&parm);
    parm.msg_lev = GLP_MSG_OFF;
    const int code = glp_interior(lp, &parm);
    if (code == GLP_ENOFEAS) {
      return absl::FailedPreconditionError("lpal: the LP has no feasible (or no bounded) solution");
    }
    if (code != 0) return absl::InternalError(absl::StrCat("lpal: glp_interior returned ", code));
    status = glp_ipt_status(lp);
  }
  sum.solver_status = StatusName(status);
  if (status == GLP_NOFEAS || status == GLP_INFEAS) {
    return absl::FailedPreconditionError(absl::StrCat("lpal: ", sum.solver_status));
  }
  if (status == GLP_UNBND) {
    return absl::FailedPreconditionError(
        "lpal: the LP is unbounded (with gamma = 1 some loop never reaches the absorbing state)");
  }
  if (status != GLP_OPT) {
    return absl::InternalError(absl::StrCat("lpal: GLPK ended with ", sum.solver_status));
  }
  const bool simplex = options.method == LpMethod::kSimplex;
  auto col_value = [&](int c) { return simplex ? glp_get_col_prim(lp, c) : glp_ipt_col_prim(lp, c); };
  auto row_dual = [&](int r) { return simplex ? glp_get_row_dual(lp, r) : glp_ipt_row_dual(lp, r); };

  sum.margin = col_value(col_b);
  result.occupancy = Matrix::Zero(ns, na);
  for (int32_t s = 0; s < ns; ++s) {
    if (s == absorbing) continue;
    for (int32_t a = 0; a < na; ++a) {
      // Round-off in the solver can leave tiny negatives on non-basic columns.
      result.occupancy(s, a) = std::max(0.0, col_value(col_of_state[s] + a));
    }
  }
  // Maximisation with ">=" rows: the duals are <= 0 and sum to -1 (the dual
  // constraint of the free column B).
  sum.feature_weights = Vector::Zero(nf);
  for (Eigen::Index i = 0; i < nf; ++i) {
    for (int32_t k = 0; k < signs; ++k) {
      const double y = -row_dual(num_flow + 1 + static_cast<int32_t>(i) * signs + k);
      sum.feature_weights(i) += k == 0 ? y : -y;
    }
  }

  const Vector state_mass = result.occupancy.rowwise().sum();
  const double threshold = options.zero_occupancy * state_mass.maxCoeff();
  result.policy.resize(ns, na);
  for (int32_t s = 0; s < ns; ++s) {
    if (s != absorbing && state_mass(s) > threshold && state_mass(s) > 0.0) {
      result.policy.row(s) = result.occupancy.row(s) / state_mass(s);
    } else {
      result.policy.row(s).setConstant(1.0 / na);
      if (s != absorbing) ++sum.unreached_states;
    }
  }
  result.feature_expectations = Vector::Zero(nf);
  for (int32_t s = 0; s < ns; ++s)
    for (int32_t a = 0; a < na; ++a)
      if (result.occupancy(s, a) != 0.0)
        result.feature_expectations +=
            result.occupancy(s, a) * features.row(static_cast<int64_t>(s) * na + a).transpose();
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace crirl
