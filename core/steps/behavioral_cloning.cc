#include "core/steps/behavioral_cloning.h"

#include <chrono>
#include <cmath>
#include <map>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl {
namespace {

// The visited states' data, gathered once so that every evaluation and
// every CG product is two small GEMMs over all states at once (per-state
// row products allocated temporaries and dominated BC's time).
struct StateData {
  std::vector<int32_t> states;  // visited states, increasing
  Matrix features;              // |states| x num_features, row i = zeta_{states[i]}
  Matrix counts;                // |states| x |A|, normalised by the total weight
};

struct Eval {
  double objective = 0.0;
  double mean_log_likelihood = 0.0;
  Matrix gradient;               // num_features x |A| (theta layout)
  // |states| x |A|^2: row i holds state i's |A| x |A| sum_a n_sa m_sa,
  // entry (b, a) in column b |A| + a, so that the CG product runs down
  // columns over all states at once (NegHessianTimes).
  Matrix curvature;
};

Eval Evaluate(const BoltzmannPolicy& policy, const StateData& data, ConstVectorRef theta,
              double l2, bool with_curvature) {
  const int32_t na = policy.num_actions();
  const int32_t nf = policy.num_features();
  const double eps = policy.eps();
  const Eigen::Index num_states = data.features.rows();
  Eigen::Map<const Matrix> theta_mat(theta.data(), nf, na);
  Eval ev;
  if (with_curvature) ev.curvature.setZero(num_states, na * na);
  // Row i: softmax(theta^T zeta_s) with the max subtracted
  // (BoltzmannPolicy::Softmax, batched).
  Matrix softmax = data.features * theta_mat;
  Matrix g = Matrix::Zero(num_states, na);  // row i: sum_a n_sa c_sa
  Vector c, p;
  Matrix m;
  for (Eigen::Index i = 0; i < num_states; ++i) {
    auto row = softmax.row(i);
    row.array() -= row.maxCoeff();
    row = row.array().exp().matrix();
    row /= row.sum();
    p = row.transpose();
    for (int32_t a = 0; a < na; ++a) {
      const double n = data.counts(i, a);
      if (n == 0.0) continue;
      ev.mean_log_likelihood += n * std::log((1.0 - eps) * p(a) + eps / na);
      policy.ActionFactorsFromSoftmax(p, a, &c, with_curvature ? &m : nullptr);
      g.row(i) += n * c.transpose();
      if (with_curvature) {
        for (int32_t b = 0; b < na; ++b)
          for (int32_t a2 = 0; a2 < na; ++a2) ev.curvature(i, b * na + a2) += n * m(b, a2);
      }
    }
  }
  ev.gradient = data.features.transpose() * g;
  ev.objective = ev.mean_log_likelihood - 0.5 * l2 * theta.squaredNorm();
  ev.gradient -= l2 * theta_mat;
  return ev;
}

// (-Hessian of L) v, in Kronecker form: kron(M, z z^T) vec(V) = vec(z z^T V M),
// summed over the states: l2 V - Z^T W with W's row i = (Z V)_i M_i.
// `zv` and `w` are |states| x |A| scratch. W's column a is
// sum_b (Z V)_{:, b} .* M_{:, (b, a)}: |A|^2 vector operations over the
// states instead of one |A| x |A| GEMV call per state (those calls'
// overhead was an eighth of a bootstrap replicate's time on Taxi-100).
Matrix NegHessianTimes(const StateData& data, const Eval& ev, const Matrix& v, double l2,
                       Matrix* zv, Matrix* w) {
  zv->noalias() = data.features * v;
  const Eigen::Index na = zv->cols();
  for (Eigen::Index a = 0; a < na; ++a) {
    w->col(a) = zv->col(0).cwiseProduct(ev.curvature.col(a));
    for (Eigen::Index b = 1; b < na; ++b)
      w->col(a) += zv->col(b).cwiseProduct(ev.curvature.col(b * na + a));
  }
  Matrix out = l2 * v;
  out.noalias() -= data.features.transpose() * (*w);
  return out;
}

}  // namespace

absl::Status BcOptions::Validate() const {
  if (!(l2 >= 0.0) || !std::isfinite(l2)) {
    return absl::InvalidArgumentError(absl::StrCat("bc.l2: ", l2, " must be finite and >= 0"));
  }
  if (max_iterations < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("bc.max_iterations: ", max_iterations, " must be >= 1"));
  }
  if (!(gradient_tolerance > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("bc.gradient_tolerance: ", gradient_tolerance, " must be > 0"));
  }
  if (max_cg_iterations < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("bc.max_cg_iterations: ", max_cg_iterations, " must be >= 1"));
  }
  return absl::OkStatus();
}

std::vector<WeightedPair> SamplesFromDataset(const FiniteDataset& dataset) {
  std::vector<WeightedPair> out;
  out.reserve(dataset.NumSteps());
  for (const Episode& e : dataset.episodes)
    for (const Step& s : e.steps) out.push_back({s.state, s.action, 1.0});
  return out;
}

absl::StatusOr<BcResult> FitBoltzmann(const BoltzmannPolicy& policy,
                                      const std::vector<WeightedPair>& samples,
                                      const BcOptions& options,
                                      const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (samples.empty()) return absl::InvalidArgumentError("samples: no samples to fit");
  const int32_t na = policy.num_actions();
  const int32_t nf = policy.num_features();
  std::map<int32_t, Vector> by_state;
  double total = 0.0;
  for (size_t j = 0; j < samples.size(); ++j) {
    const WeightedPair& p = samples[j];
    if (p.state < 0 || p.state >= policy.num_states()) {
      return absl::InvalidArgumentError(absl::StrCat("samples[", j, "].state: ", p.state,
                                                     " is out of range [0, ",
                                                     policy.num_states(), ")"));
    }
    if (p.action < 0 || p.action >= na) {
      return absl::InvalidArgumentError(absl::StrCat(
          "samples[", j, "].action: ", p.action, " is out of range [0, ", na, ")"));
    }
    if (!(p.weight >= 0.0) || !std::isfinite(p.weight)) {
      return absl::InvalidArgumentError(
          absl::StrCat("samples[", j, "].weight: ", p.weight, " must be finite and >= 0"));
    }
    auto [it, inserted] = by_state.try_emplace(p.state, Vector::Zero(na));
    it->second(p.action) += p.weight;
    total += p.weight;
  }
  if (!(total > 0.0)) return absl::InvalidArgumentError("samples: all weights are zero");
  StateData data;
  data.features.resize(static_cast<Eigen::Index>(by_state.size()), nf);
  data.counts.resize(static_cast<Eigen::Index>(by_state.size()), na);
  for (auto& [s, counts] : by_state) {
    const Eigen::Index i = static_cast<Eigen::Index>(data.states.size());
    data.states.push_back(s);
    data.features.row(i) = policy.features().row(s);
    data.counts.row(i) = counts.transpose() / total;
  }
  Matrix zv(data.features.rows(), na), w(data.features.rows(), na);

  Vector theta = Vector::Zero(policy.num_params());
  if (options.initial_theta.size() > 0) {
    if (options.initial_theta.size() != theta.size() || !options.initial_theta.allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "bc.initial_theta: ", options.initial_theta.size(), " values (finite), expected ",
          theta.size()));
    }
    theta = options.initial_theta;
  }
  BcResult result;
  Eval ev = Evaluate(policy, data, theta, options.l2, /*with_curvature=*/true);
  int32_t it = 0;
  int64_t cg_iterations = 0;
  double gnorm = ev.gradient.cwiseAbs().maxCoeff();
  // Levenberg damping: grows when a step fails, shrinks when it succeeds.
  double damping = 1e-3;
  for (; it < options.max_iterations && gnorm > options.gradient_tolerance; ++it) {
    // Solve (-H + damping I) d = g by conjugate gradients. -H is PSD for
    // eps = 0 (log-likelihood concave); for eps > 0 it may not be, and CG
    // stops at the first direction of non-positive curvature.
    const Matrix& g = ev.gradient;
    Matrix d = Matrix::Zero(nf, na);
    Matrix r = g;
    Matrix p = r;
    double rr = r.squaredNorm();
    const double cg_tol = std::min(0.1, std::sqrt(gnorm)) * std::sqrt(rr);
    for (int32_t k = 0; k < options.max_cg_iterations && std::sqrt(rr) > cg_tol; ++k) {
      CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"bc", 0.0, absl::StrCat("iteration ", it)}));
      Matrix hp = NegHessianTimes(data, ev, p, options.l2, &zv, &w) + damping * p;
      ++cg_iterations;
      const double curv = (p.array() * hp.array()).sum();
      if (curv <= 1e-300) {
        if (k == 0) d = g;  // fall back to steepest ascent
        break;
      }
      const double alpha = rr / curv;
      d += alpha * p;
      r -= alpha * hp;
      const double rr_new = r.squaredNorm();
      p = r + (rr_new / rr) * p;
      rr = rr_new;
    }
    // Backtracking (Armijo) on L along d.
    const double slope = (g.array() * d.array()).sum();
    double step = 1.0;
    bool accepted = false;
    Vector trial;
    Eval trial_ev;
    for (int32_t ls = 0; ls < 40; ++ls) {
      trial = theta + step * Eigen::Map<const Vector>(d.data(), d.size());
      trial_ev = Evaluate(policy, data, trial, options.l2, /*with_curvature=*/false);
      if (std::isfinite(trial_ev.objective) &&
          trial_ev.objective >= ev.objective + 1e-4 * step * slope) {
        accepted = true;
        break;
      }
      step *= 0.5;
    }
    if (!accepted) {
      damping *= 10.0;
      if (damping > 1e8) break;
      continue;
    }
    damping = std::max(1e-8, damping * (step == 1.0 ? 0.3 : 1.0));
    theta = std::move(trial);
    ev = Evaluate(policy, data, theta, options.l2, /*with_curvature=*/true);
    gnorm = ev.gradient.cwiseAbs().maxCoeff();
  }
  result.summary.converged = gnorm <= options.gradient_tolerance;
  result.summary.iterations = it;
  result.summary.cg_iterations = cg_iterations;
  result.summary.gradient_norm = gnorm;
  result.summary.objective = ev.objective;
  result.summary.mean_log_likelihood = ev.mean_log_likelihood;
  result.summary.theta_norm = theta.norm();
  result.summary.num_samples = static_cast<int64_t>(samples.size());
  double taken = 0.0;
  for (size_t i = 0; i < data.states.size(); ++i) {
    taken += data.counts.row(static_cast<Eigen::Index>(i))
                 .dot(policy.Probabilities(theta, data.states[i]).transpose());
  }
  result.summary.mean_taken_probability = taken;
  result.theta = std::move(theta);
  result.summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace crirl
