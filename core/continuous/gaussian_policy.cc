#include "core/continuous/gaussian_policy.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl {
namespace {

constexpr double kSymmetryTolerance = 1e-12;
constexpr double kMinRcond = 1e-15;
constexpr double kMinPivotRatio = 1e-15;  // times the dimension

absl::Status CheckRidge(double ridge) {
  if (!(ridge >= 0.0) || !std::isfinite(ridge)) {
    return absl::InvalidArgumentError(absl::StrCat("ridge: ", ridge, " must be finite and >= 0"));
  }
  return absl::OkStatus();
}

absl::Status CheckSamples(ConstMatrixRef states, ConstMatrixRef actions, int32_t state_dim,
                          int32_t action_dim) {
  if (states.rows() == 0) return absl::InvalidArgumentError("states: no samples");
  if (states.cols() != state_dim) {
    return absl::InvalidArgumentError(
        absl::StrCat("states: ", states.cols(), " columns, expected state_dim = ", state_dim));
  }
  if (actions.rows() != states.rows()) {
    return absl::InvalidArgumentError(absl::StrCat("actions: ", actions.rows(), " rows, expected ",
                                                   states.rows(), " (one per state)"));
  }
  if (actions.cols() != action_dim) {
    return absl::InvalidArgumentError(
        absl::StrCat("actions: ", actions.cols(), " columns, expected action_dim = ", action_dim));
  }
  if (!states.allFinite()) {
    return absl::InvalidArgumentError("states: contains NaN or infinite values");
  }
  if (!actions.allFinite()) {
    return absl::InvalidArgumentError("actions: contains NaN or infinite values");
  }
  return absl::OkStatus();
}

// Solves the SPD (in exact arithmetic: PSD + ridge) system `normal x = rhs`.
absl::StatusOr<Matrix> SolveNormalEquations(const Matrix& normal, const Matrix& rhs) {
  Eigen::LDLT<Matrix> ldlt(normal);
  // LDL^T silently pseudo-inverts zero pivots, so also check the pivot ratio.
  const bool ok = ldlt.info() == Eigen::Success && ldlt.isPositive() &&
                  ldlt.vectorD().minCoeff() > kMinPivotRatio * static_cast<double>(normal.rows()) *
                                                  ldlt.vectorD().maxCoeff() &&
                  ldlt.rcond() >= kMinRcond;
  if (!ok) {
    return absl::InvalidArgumentError(
        absl::StrCat("ridge: the normal equations are singular or ill-conditioned (reciprocal "
                     "condition estimate ",
                     ldlt.info() == Eigen::Success ? ldlt.rcond() : 0.0,
                     "); the features/states are (nearly) collinear, use ridge > 0"));
  }
  Matrix x = ldlt.solve(rhs);
  if (!x.allFinite()) {
    return absl::InvalidArgumentError(
        "ridge: the normal equations gave a non-finite solution; use ridge > 0");
  }
  return x;
}

}  // namespace

// ---------------------------------------------------------------------------
// GaussianLinearPolicy

absl::StatusOr<GaussianLinearPolicy> GaussianLinearPolicy::Create(Matrix covariance,
                                                                  int32_t state_dim,
                                                                  GainStructure structure) {
  if (state_dim < 1) {
    return absl::InvalidArgumentError(absl::StrCat("state_dim: ", state_dim, " must be >= 1"));
  }
  if (covariance.rows() == 0 || covariance.rows() != covariance.cols()) {
    return absl::InvalidArgumentError(absl::StrCat("covariance: ", covariance.rows(), " x ",
                                                   covariance.cols(),
                                                   ", expected a non-empty square matrix"));
  }
  if (!covariance.allFinite()) {
    return absl::InvalidArgumentError("covariance: contains NaN or infinite values");
  }
  const double scale = std::max(1.0, covariance.cwiseAbs().maxCoeff());
  if ((covariance - covariance.transpose()).cwiseAbs().maxCoeff() > kSymmetryTolerance * scale) {
    return absl::InvalidArgumentError("covariance: not symmetric");
  }
  covariance = 0.5 * (covariance + covariance.transpose()).eval();
  Eigen::LLT<Matrix> llt(covariance);
  if (llt.info() != Eigen::Success) {
    return absl::InvalidArgumentError("covariance: not positive definite");
  }
  Matrix cholesky = llt.matrixL();
  if (!(cholesky.diagonal().minCoeff() > 0.0)) {
    return absl::InvalidArgumentError("covariance: not positive definite");
  }
  const int64_t da = covariance.rows();
  Matrix precision = llt.solve(Matrix::Identity(da, da));
  precision = 0.5 * (precision + precision.transpose()).eval();
  if (!precision.allFinite()) {
    return absl::InvalidArgumentError("covariance: numerically singular");
  }
  const double log_det = 2.0 * cholesky.diagonal().array().log().sum();
  const double log_norm =
      -0.5 * (static_cast<double>(da) * std::log(2.0 * std::numbers::pi) + log_det);
  return GaussianLinearPolicy(std::move(covariance), std::move(precision), std::move(cholesky),
                              log_norm, state_dim, structure);
}

int32_t GaussianLinearPolicy::num_diagonal() const { return std::min(action_dim(), state_dim_); }

int32_t GaussianLinearPolicy::num_params() const {
  return structure_ == GainStructure::kFull ? action_dim() * state_dim_ : num_diagonal();
}

Matrix GaussianLinearPolicy::Gain(ConstVectorRef theta) const {
  assert(theta.size() == num_params());
  if (structure_ == GainStructure::kFull) {
    return Eigen::Map<const Matrix>(theta.data(), action_dim(), state_dim_);
  }
  Matrix k = Matrix::Zero(action_dim(), state_dim_);
  for (int32_t i = 0; i < num_diagonal(); ++i) k(i, i) = theta(i);
  return k;
}

Vector GaussianLinearPolicy::ThetaFromGain(ConstMatrixRef gain) const {
  assert(gain.rows() == action_dim() && gain.cols() == state_dim_);
  if (structure_ == GainStructure::kFull) {
    Vector theta(num_params());
    Eigen::Map<Matrix>(theta.data(), action_dim(), state_dim_) = gain;
    return theta;
  }
  return gain.diagonal().head(num_diagonal());
}

Vector GaussianLinearPolicy::Mean(ConstVectorRef theta, ConstVectorRef s) const {
  assert(s.size() == state_dim_);
  if (structure_ == GainStructure::kFull) {
    return Eigen::Map<const Matrix>(theta.data(), action_dim(), state_dim_) * s;
  }
  Vector mean = Vector::Zero(action_dim());
  const int32_t m = num_diagonal();
  mean.head(m) = theta.head(m).cwiseProduct(s.head(m));
  return mean;
}

double GaussianLinearPolicy::LogDensity(ConstVectorRef theta, ConstVectorRef s,
                                        ConstVectorRef a) const {
  assert(a.size() == action_dim());
  const Vector r = a - Mean(theta, s);
  const Vector z = cholesky_.triangularView<Eigen::Lower>().solve(r);
  return log_norm_ - 0.5 * z.squaredNorm();
}

Matrix GaussianLinearPolicy::Whiten(ConstMatrixRef x) const {
  assert(x.rows() == action_dim());
  return cholesky_.triangularView<Eigen::Lower>().solve(x);
}

Vector GaussianLinearPolicy::Score(ConstVectorRef theta, ConstVectorRef s, ConstVectorRef a) const {
  assert(a.size() == action_dim());
  const Vector pr = precision_ * (a - Mean(theta, s));
  if (structure_ == GainStructure::kFull) {
    Vector g(num_params());
    Eigen::Map<Matrix>(g.data(), action_dim(), state_dim_) = pr * s.transpose();
    return g;
  }
  const int32_t m = num_diagonal();
  return pr.head(m).cwiseProduct(s.head(m));
}

Matrix GaussianLinearPolicy::LogHessian(ConstVectorRef theta, ConstVectorRef s,
                                        ConstVectorRef a) const {
  assert(s.size() == state_dim_);
  if (structure_ == GainStructure::kFull) {
    const int32_t da = action_dim();
    Matrix h(num_params(), num_params());
    for (int32_t j = 0; j < state_dim_; ++j)
      for (int32_t jp = 0; jp < state_dim_; ++jp)
        h.block(j * da, jp * da, da, da) = -(s(j) * s(jp)) * precision_;
    return h;
  }
  const int32_t m = num_diagonal();
  return -(s.head(m) * s.head(m).transpose()).cwiseProduct(precision_.topLeftCorner(m, m));
}

Vector GaussianLinearPolicy::Sample(ConstVectorRef theta, ConstVectorRef s,
                                    std::mt19937_64* rng) const {
  std::normal_distribution<double> normal(0.0, 1.0);
  Vector z(action_dim());
  for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = normal(*rng);
  return Mean(theta, s) + cholesky_.triangularView<Eigen::Lower>() * z;
}

Vector GaussianLinearPolicy::LogDensities(ConstVectorRef theta, ConstMatrixRef states,
                                          ConstMatrixRef actions) const {
  assert(states.rows() == actions.rows());
  const Matrix gain = Gain(theta);
  // Residuals as columns: R = A^T - K S^T (action_dim x n).
  const Matrix r = actions.transpose() - gain * states.transpose();
  const Matrix z = cholesky_.triangularView<Eigen::Lower>().solve(r);
  return (log_norm_ - 0.5 * z.colwise().squaredNorm().array()).matrix().transpose();
}

Matrix GaussianLinearPolicy::ScoreMatrix(ConstVectorRef theta, ConstMatrixRef states,
                                         ConstMatrixRef actions) const {
  assert(states.rows() == actions.rows() && states.cols() == state_dim_ &&
         actions.cols() == action_dim());
  const Matrix gain = Gain(theta);
  const Matrix q = (actions - states * gain.transpose()) * precision_;  // n x da, row = (P r)^T
  const int32_t da = action_dim();
  if (structure_ == GainStructure::kFull) {
    Matrix out(states.rows(), num_params());
    for (int32_t j = 0; j < state_dim_; ++j)
      out.middleCols(j * da, da) = q.array().colwise() * states.col(j).array();
    return out;
  }
  const int32_t m = num_diagonal();
  return q.leftCols(m).cwiseProduct(states.leftCols(m));
}

Matrix GaussianLinearPolicy::LogHessianSum(ConstMatrixRef states) const {
  assert(states.cols() == state_dim_);
  const Matrix g = states.transpose() * states;
  if (structure_ == GainStructure::kFull) {
    const int32_t da = action_dim();
    Matrix h(num_params(), num_params());
    for (int32_t j = 0; j < state_dim_; ++j)
      for (int32_t jp = 0; jp < state_dim_; ++jp)
        h.block(j * da, jp * da, da, da) = -g(j, jp) * precision_;
    return h;
  }
  const int32_t m = num_diagonal();
  return -g.topLeftCorner(m, m).cwiseProduct(precision_.topLeftCorner(m, m));
}

// ---------------------------------------------------------------------------
// GaussianRbfPolicy

absl::StatusOr<GaussianRbfPolicy> GaussianRbfPolicy::Create(Matrix centres, Vector deltas,
                                                            double variance, bool bias_feature) {
  if (centres.rows() == 0 || centres.cols() == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("centres: ", centres.rows(), " x ", centres.cols(), ", expected non-empty"));
  }
  if (!centres.allFinite()) {
    return absl::InvalidArgumentError("centres: contains NaN or infinite values");
  }
  if (deltas.size() != 1 && deltas.size() != centres.rows()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "deltas: size ", deltas.size(), ", expected 1 or num_centres = ", centres.rows()));
  }
  for (Eigen::Index i = 0; i < deltas.size(); ++i) {
    if (!(deltas(i) > 0.0) || !std::isfinite(deltas(i))) {
      return absl::InvalidArgumentError(
          absl::StrCat("deltas[", i, "]: ", deltas(i), " must be finite and > 0"));
    }
  }
  if (!(variance > 0.0) || !std::isfinite(variance)) {
    return absl::InvalidArgumentError(
        absl::StrCat("variance: ", variance, " must be finite and > 0"));
  }
  if (deltas.size() == 1 && centres.rows() != 1) {
    deltas = Vector::Constant(centres.rows(), deltas(0));
  }
  return GaussianRbfPolicy(std::move(centres), std::move(deltas), variance, bias_feature);
}

absl::StatusOr<Matrix> GaussianRbfPolicy::GridCentres(ConstVectorRef lower, ConstVectorRef upper,
                                                      const std::vector<int32_t>& counts) {
  const Eigen::Index d = lower.size();
  if (d == 0) return absl::InvalidArgumentError("lower: empty");
  if (upper.size() != d) {
    return absl::InvalidArgumentError(
        absl::StrCat("upper: size ", upper.size(), ", expected ", d, " (size of lower)"));
  }
  if (static_cast<Eigen::Index>(counts.size()) != d) {
    return absl::InvalidArgumentError(
        absl::StrCat("counts: size ", counts.size(), ", expected ", d, " (size of lower)"));
  }
  int64_t total = 1;
  for (Eigen::Index i = 0; i < d; ++i) {
    if (!std::isfinite(lower(i)) || !std::isfinite(upper(i)) || !(lower(i) <= upper(i))) {
      return absl::InvalidArgumentError(absl::StrCat("upper[", i, "]: bounds [", lower(i), ", ",
                                                     upper(i), "] are not finite and ordered"));
    }
    if (counts[i] < 1) {
      return absl::InvalidArgumentError(
          absl::StrCat("counts[", i, "]: ", counts[i], " must be >= 1"));
    }
    total *= counts[i];
    if (total > (int64_t{1} << 26)) {
      return absl::InvalidArgumentError("counts: grid has more than 2^26 centres");
    }
  }
  Matrix out(total, d);
  for (int64_t row = 0; row < total; ++row) {
    int64_t rest = row;
    for (Eigen::Index i = d - 1; i >= 0; --i) {
      const int64_t idx = rest % counts[i];
      rest /= counts[i];
      out(row, i) = counts[i] == 1 ? 0.5 * (lower(i) + upper(i))
                                   : lower(i) + (upper(i) - lower(i)) * static_cast<double>(idx) /
                                                    static_cast<double>(counts[i] - 1);
    }
  }
  return out;
}

Vector GaussianRbfPolicy::Features(ConstVectorRef s) const {
  assert(s.size() == state_dim());
  Vector phi(num_params());
  const int32_t nc = num_centres();
  phi.head(nc) =
      (-(deltas_.array() * (centres_.rowwise() - s.transpose()).rowwise().squaredNorm().array()))
          .exp()
          .matrix();
  if (bias_feature_) phi(nc) = 1.0;
  return phi;
}

Matrix GaussianRbfPolicy::FeatureMatrix(ConstMatrixRef states) const {
  assert(states.cols() == state_dim());
  const int32_t nc = num_centres();
  Matrix phi(states.rows(), num_params());
  // ||s - c||^2 = ||s||^2 + ||c||^2 - 2 s^T c, clamped at 0 against round-off.
  const Vector s2 = states.rowwise().squaredNorm();
  const Vector c2 = centres_.rowwise().squaredNorm();
  Matrix d2 = -2.0 * states * centres_.transpose();
  d2.colwise() += s2;
  d2.rowwise() += c2.transpose();
  phi.leftCols(nc) =
      (-(d2.array().max(0.0).rowwise() * deltas_.transpose().array())).exp().matrix();
  if (bias_feature_) phi.col(nc).setOnes();
  return phi;
}

double GaussianRbfPolicy::Mean(ConstVectorRef theta, ConstVectorRef s) const {
  assert(theta.size() == num_params());
  return theta.dot(Features(s));
}

double GaussianRbfPolicy::LogDensity(ConstVectorRef theta, ConstVectorRef s, double a) const {
  const double r = a - Mean(theta, s);
  return -0.5 * std::log(2.0 * std::numbers::pi * variance_) - 0.5 * r * r / variance_;
}

Vector GaussianRbfPolicy::Score(ConstVectorRef theta, ConstVectorRef s, double a) const {
  const Vector phi = Features(s);
  return ((a - theta.dot(phi)) / variance_) * phi;
}

Matrix GaussianRbfPolicy::LogHessian(ConstVectorRef theta, ConstVectorRef s, double a) const {
  // -phi phi^T / sigma^2, not the (a - y) phi phi^T / sigma^2 of thesis B.6.
  const Vector phi = Features(s);
  return -(phi * phi.transpose()) / variance_;
}

double GaussianRbfPolicy::Sample(ConstVectorRef theta, ConstVectorRef s,
                                 std::mt19937_64* rng) const {
  std::normal_distribution<double> normal(0.0, std::sqrt(variance_));
  return Mean(theta, s) + normal(*rng);
}

Vector GaussianRbfPolicy::LogDensities(ConstVectorRef theta, ConstMatrixRef states,
                                       ConstMatrixRef actions) const {
  assert(actions.rows() == states.rows() && actions.cols() == 1);
  const Vector r = actions.col(0) - FeatureMatrix(states) * theta;
  return (-0.5 * std::log(2.0 * std::numbers::pi * variance_) -
          0.5 * r.array().square() / variance_)
      .matrix();
}

Matrix GaussianRbfPolicy::ScoreMatrix(ConstVectorRef theta, ConstMatrixRef states,
                                      ConstMatrixRef actions) const {
  assert(actions.rows() == states.rows() && actions.cols() == 1);
  Matrix phi = FeatureMatrix(states);
  const Vector c = (actions.col(0) - phi * theta) / variance_;
  phi.array().colwise() *= c.array();
  return phi;
}

Matrix GaussianRbfPolicy::LogHessianSum(ConstMatrixRef states) const {
  const Matrix phi = FeatureMatrix(states);
  return -(phi.transpose() * phi) / variance_;
}

// ---------------------------------------------------------------------------
// Behavioural cloning

absl::StatusOr<Vector> FitGaussianLinearPolicy(const GaussianLinearPolicy& policy,
                                               ConstMatrixRef states, ConstMatrixRef actions,
                                               double ridge) {
  CRIRL_RETURN_IF_ERROR(CheckRidge(ridge));
  CRIRL_RETURN_IF_ERROR(CheckSamples(states, actions, policy.state_dim(), policy.action_dim()));
  const int32_t ds = policy.state_dim();
  const Matrix g = states.transpose() * states;  // ds x ds
  if (policy.structure() == GainStructure::kFull) {
    const Matrix normal = g + ridge * Matrix::Identity(ds, ds);
    CRIRL_ASSIGN_OR_RETURN(const Matrix kt,
                           SolveNormalEquations(normal, states.transpose() * actions));
    return policy.ThetaFromGain(kt.transpose());
  }
  const int32_t m = std::min(ds, policy.action_dim());
  const Matrix& p = policy.precision();
  const Matrix pm = p.topLeftCorner(m, m);
  Matrix normal = pm.cwiseProduct(g.topLeftCorner(m, m));
  normal.diagonal() += ridge * pm.diagonal();
  const Matrix sap = states.transpose() * (actions * p);  // ds x da
  const Vector rhs = sap.diagonal().head(m);
  CRIRL_ASSIGN_OR_RETURN(const Matrix k, SolveNormalEquations(normal, rhs));
  return Vector(k.col(0));
}

absl::StatusOr<Vector> FitGaussianRbfPolicy(const GaussianRbfPolicy& policy, ConstMatrixRef states,
                                            ConstMatrixRef actions, double ridge) {
  CRIRL_RETURN_IF_ERROR(CheckRidge(ridge));
  CRIRL_RETURN_IF_ERROR(CheckSamples(states, actions, policy.state_dim(), 1));
  const Matrix phi = policy.FeatureMatrix(states);
  Matrix normal = phi.transpose() * phi;
  normal.diagonal().array() += ridge;
  CRIRL_ASSIGN_OR_RETURN(const Matrix w,
                         SolveNormalEquations(normal, phi.transpose() * actions.col(0)));
  return Vector(w.col(0));
}

absl::StatusOr<Vector> FitGaussianLinearPolicy(const GaussianLinearPolicy& policy,
                                               const ContinuousDataset& dataset, double ridge) {
  CRIRL_RETURN_IF_ERROR(ValidateContinuousDataset(dataset));
  return FitGaussianLinearPolicy(policy, dataset.StackedStates(), dataset.StackedActions(), ridge);
}

absl::StatusOr<Vector> FitGaussianRbfPolicy(const GaussianRbfPolicy& policy,
                                            const ContinuousDataset& dataset, double ridge) {
  CRIRL_RETURN_IF_ERROR(ValidateContinuousDataset(dataset));
  return FitGaussianRbfPolicy(policy, dataset.StackedStates(), dataset.StackedActions(), ridge);
}

}  // namespace crirl
