#include "core/steps/behavioral_cloning.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <string>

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
  // The same rows in compressed form when at most kSparseDensity of the
  // entries are nonzero (indicator features: 5 of 40 on Taxi, 1 of |S| for
  // one-hot states): the products below then skip the zeros' terms, which
  // add exact zeros in the dense GEMMs.
  bool sparse = false;
  RowSparseMatrix sparse_features;
  Eigen::SparseMatrix<double> sparse_features_by_column;  // the same, compressed columns

  // Z X (|states| x |A|) and Z^T Y (num_features x |A|).
  template <typename Dst>
  void Times(ConstMatrixRef x, Dst* out) const {
    if (sparse) {
      out->noalias() = sparse_features * x;
    } else {
      out->noalias() = features * x;
    }
  }
  template <typename Dst>
  void TransposeTimes(ConstMatrixRef y, Dst* out) const {
    if (sparse) {
      out->noalias() = sparse_features.transpose() * y;
    } else {
      out->noalias() = features.transpose() * y;
    }
  }
};
constexpr double kSparseDensity = 0.25;

struct Eval {
  double objective = 0.0;
  double mean_log_likelihood = 0.0;
  Matrix gradient;               // num_features x |A| (theta layout)
  // State i's |A| x |A| sum_a n_sa m_sa, entry (b, a) at index b |A| + a
  // of its slot: dense features, |states| x |A|^2 with slot = row i, so
  // that the CG product runs down columns over all states at once; sparse
  // features, |A|^2 x |states| with slot = column i, contiguous for the
  // per-state product (NegHessianTimes).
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
  if (with_curvature) {
    if (data.sparse) {
      ev.curvature.setZero(na * na, num_states);
    } else {
      ev.curvature.setZero(num_states, na * na);
    }
  }
  // Row i: softmax(theta^T zeta_s) with the max subtracted
  // (BoltzmannPolicy::Softmax, batched).
  Matrix softmax(num_states, na);
  data.Times(theta_mat, &softmax);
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
      if (with_curvature && data.sparse) {
        double* slot = ev.curvature.col(i).data();
        for (int32_t b = 0; b < na; ++b)
          for (int32_t a2 = 0; a2 < na; ++a2) slot[b * na + a2] += n * m(b, a2);
      } else if (with_curvature) {
        for (int32_t b = 0; b < na; ++b)
          for (int32_t a2 = 0; a2 < na; ++a2) ev.curvature(i, b * na + a2) += n * m(b, a2);
      }
    }
  }
  data.TransposeTimes(g, &ev.gradient);
  ev.objective = ev.mean_log_likelihood - 0.5 * l2 * theta.squaredNorm();
  ev.gradient -= l2 * theta_mat;
  return ev;
}

// Scratch of the CG products, allocated once per fit.
struct Workspace {
  Matrix zv, w;  // dense features: |states| x |A|
  // Sparse features: V, W and Z^T W with the |A| values of a feature (a
  // state) contiguous.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> v_rows, w_rows, out_rows;
};

// The sparse features' product in two passes: per state i, W_i = (Z V)_i M_i
// gathered from its few features' rows of V; per feature f, (Z^T W)_f
// gathered from its states' rows of W (Z^T in compressed columns). Both
// accumulate in registers: scattering z_i W_i into Z^T W's rows instead
// chained every state's stores to the previous one's through the rows of
// the features they share. kNa = |A| when it is small and fixed, 0 for any
// (`na` then gives it).
template <int kNa>
void SparseNegHessianProduct(const StateData& data, const Eval& ev, Eigen::Index na_runtime,
                             Workspace* ws) {
  constexpr int kMax = kNa > 0 ? kNa : 1;
  const Eigen::Index na = kNa > 0 ? kNa : na_runtime;
  const RowSparseMatrix& z = data.sparse_features;
  const double* vr = ws->v_rows.data();
  double* w_rows = ws->w_rows.data();
  {
    const int* outer = z.outerIndexPtr();
    const int* inner = z.innerIndexPtr();
    const double* values = z.valuePtr();
    for (Eigen::Index i = 0; i < z.outerSize(); ++i) {
      double zv_fixed[kMax];
      double* zv = kNa > 0 ? zv_fixed : ws->zv.data();
      for (Eigen::Index c = 0; c < na; ++c) zv[c] = 0.0;
      for (int k = outer[i]; k < outer[i + 1]; ++k) {
        const double zik = values[k];
        const double* row = vr + static_cast<Eigen::Index>(inner[k]) * na;
        for (Eigen::Index c = 0; c < na; ++c) zv[c] += zik * row[c];
      }
      const double* m = ev.curvature.col(i).data();
      double* w = w_rows + i * na;
      for (Eigen::Index a = 0; a < na; ++a) w[a] = zv[0] * m[a];
      for (Eigen::Index b = 1; b < na; ++b) {
        const double zb = zv[b];
        const double* mb = m + b * na;
        for (Eigen::Index a = 0; a < na; ++a) w[a] += zb * mb[a];
      }
    }
  }
  const Eigen::SparseMatrix<double>& zt = data.sparse_features_by_column;
  const int* outer = zt.outerIndexPtr();
  const int* inner = zt.innerIndexPtr();
  const double* values = zt.valuePtr();
  for (Eigen::Index f = 0; f < zt.outerSize(); ++f) {
    double acc_fixed[kMax];
    double* acc = kNa > 0 ? acc_fixed : ws->out_rows.row(f).data();
    for (Eigen::Index c = 0; c < na; ++c) acc[c] = 0.0;
    for (int k = outer[f]; k < outer[f + 1]; ++k) {
      const double zif = values[k];
      const double* w = w_rows + static_cast<Eigen::Index>(inner[k]) * na;
      for (Eigen::Index c = 0; c < na; ++c) acc[c] += zif * w[c];
    }
    if (kNa > 0) {
      for (Eigen::Index c = 0; c < na; ++c) ws->out_rows(f, c) = acc[c];
    }
  }
}

// (-Hessian of L) v, in Kronecker form: kron(M, z z^T) vec(V) = vec(z z^T V M),
// summed over the states: l2 V - Z^T W with W's row i = (Z V)_i M_i.
// Dense features: W's column a is sum_b (Z V)_{:, b} .* M_{:, (b, a)}, |A|^2
// vector operations over the states between two GEMMs (one |A| x |A| GEMV
// call per state was an eighth of a bootstrap replicate's time on
// Taxi-100). Sparse features: SparseNegHessianProduct.
Matrix NegHessianTimes(const StateData& data, const Eval& ev, const Matrix& v, double l2,
                       Workspace* ws) {
  const Eigen::Index na = v.cols();
  if (!data.sparse) {
    data.Times(v, &ws->zv);
    for (Eigen::Index a = 0; a < na; ++a) {
      ws->w.col(a) = ws->zv.col(0).cwiseProduct(ev.curvature.col(a));
      for (Eigen::Index b = 1; b < na; ++b)
        ws->w.col(a) += ws->zv.col(b).cwiseProduct(ev.curvature.col(b * na + a));
    }
    Matrix out(v.rows(), v.cols());
    data.TransposeTimes(ws->w, &out);
    return l2 * v - out;
  }
  ws->v_rows = v;
  switch (na) {
    case 2: SparseNegHessianProduct<2>(data, ev, na, ws); break;
    case 3: SparseNegHessianProduct<3>(data, ev, na, ws); break;
    case 4: SparseNegHessianProduct<4>(data, ev, na, ws); break;
    case 5: SparseNegHessianProduct<5>(data, ev, na, ws); break;
    case 6: SparseNegHessianProduct<6>(data, ev, na, ws); break;
    case 7: SparseNegHessianProduct<7>(data, ev, na, ws); break;
    case 8: SparseNegHessianProduct<8>(data, ev, na, ws); break;
    default: SparseNegHessianProduct<0>(data, ev, na, ws); break;
  }
  return l2 * v - ws->out_rows;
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
  const Eigen::Index nonzeros = (data.features.array() != 0.0).count();
  if (static_cast<double>(nonzeros) <=
      kSparseDensity * static_cast<double>(data.features.size())) {
    data.sparse = true;
    data.sparse_features = data.features.sparseView(0.0, 0.0);
    data.sparse_features.makeCompressed();
    data.sparse_features_by_column = data.sparse_features;
    data.sparse_features_by_column.makeCompressed();
  }
  Workspace workspace;
  if (data.sparse) {
    workspace.zv.resize(na, 1);  // one state's (Z V)_i when |A| > 8
    workspace.w_rows.resize(data.features.rows(), na);
    workspace.out_rows.resize(nf, na);
  } else {
    workspace.zv.resize(data.features.rows(), na);
    workspace.w.resize(data.features.rows(), na);
  }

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
    const std::string what = progress ? absl::StrCat("iteration ", it) : std::string();
    for (int32_t k = 0; k < options.max_cg_iterations && std::sqrt(rr) > cg_tol; ++k) {
      CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"bc", 0.0, what}));
      Matrix hp = NegHessianTimes(data, ev, p, options.l2, &workspace) + damping * p;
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
