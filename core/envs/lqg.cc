#include "core/envs/lqg.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"

namespace crirl::lqg {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Relative tolerance on the symmetry of Q, R and Sigma.
constexpr double kSymmetryTolerance = 1e-12;

// Portable uniform double in [0, 1) from the top 53 bits of one draw (as in
// finite_mdp.cc: std::*_distribution differ between standard libraries).
double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// Standard normals by the Box-Muller transform, written by hand for
// reproducibility across standard libraries: each pair of uniforms
// (u1 in (0, 1], u2 in [0, 1)) yields two normals, returned in turn.
class NormalSource {
 public:
  explicit NormalSource(uint64_t seed) : rng_(seed) {}

  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - Uniform01(rng_);  // (0, 1]: log(u1) is finite
    const double u2 = Uniform01(rng_);
    const double radius = std::sqrt(-2.0 * std::log(u1));
    const double angle = 2.0 * kPi * u2;
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }

 private:
  std::mt19937_64 rng_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

absl::Status CheckShape(ConstMatrixRef m, Eigen::Index rows, Eigen::Index cols,
                        const char* name, const char* rows_name,
                        const char* cols_name) {
  if (m.rows() != rows) {
    return absl::InvalidArgumentError(absl::StrCat(
        name, ": has ", m.rows(), " rows, expected ", rows_name, " = ", rows));
  }
  if (m.cols() != cols) {
    return absl::InvalidArgumentError(absl::StrCat(
        name, ": has ", m.cols(), " columns, expected ", cols_name, " = ", cols));
  }
  return CheckFiniteEntries(m, name);
}

// Symmetric, and its smallest eigenvalue >= 0 (strictly > 0 when
// `definite`), with a tolerance relative to the largest magnitude.
absl::Status CheckSymmetricSemidefinite(ConstMatrixRef m, const char* name,
                                        bool definite) {
  const double scale = std::max(1.0, m.cwiseAbs().maxCoeff());
  const double asymmetry = (m - m.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > kSymmetryTolerance * scale) {
    return absl::InvalidArgumentError(absl::StrCat(
        name, ": is not symmetric (max |M - M^T| = ", asymmetry, ")"));
  }
  const Matrix sym = 0.5 * (m + m.transpose());
  Eigen::SelfAdjointEigenSolver<Matrix> eig(sym, Eigen::EigenvaluesOnly);
  const double smallest = eig.eigenvalues().minCoeff();
  if (definite ? !(smallest > 0.0) : smallest < -1e-12 * scale) {
    return absl::InvalidArgumentError(absl::StrCat(
        name, ": is not positive ", definite ? "definite" : "semidefinite",
        " (smallest eigenvalue ", smallest, ")"));
  }
  return absl::OkStatus();
}

absl::Status CheckClip(double clip, const char* name) {
  // +inf is allowed (no clipping); NaN, 0 and negatives are not.
  if (!(clip > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat(name, ": ", clip, " is not positive"));
  }
  return absl::OkStatus();
}

// K (m x n) finite and Sigma (m x m) symmetric PSD.
absl::Status ValidatePolicy(const LqgSpec& spec, ConstMatrixRef K,
                            ConstMatrixRef Sigma) {
  CRIRL_RETURN_IF_ERROR(CheckShape(K, spec.action_dim(), spec.state_dim(), "K",
                                   "action_dim", "state_dim"));
  CRIRL_RETURN_IF_ERROR(CheckShape(Sigma, spec.action_dim(), spec.action_dim(),
                                   "Sigma", "action_dim", "action_dim"));
  return CheckSymmetricSemidefinite(Sigma, "Sigma", /*definite=*/false);
}

// L with L L^T = Sigma: the Cholesky factor when Sigma is PD (exactly
// sigma I for Sigma = sigma^2 I), else V sqrt(D) from its eigendecomposition
// (singular PSD Sigma, e.g. 0 for a deterministic policy).
Matrix CovarianceFactor(ConstMatrixRef sigma) {
  const Matrix sym = 0.5 * (sigma + sigma.transpose());
  Eigen::LLT<Matrix> llt(sym);
  if (llt.info() == Eigen::Success) return llt.matrixL();
  Eigen::SelfAdjointEigenSolver<Matrix> eig(sym);
  const Vector root = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return eig.eigenvectors() * root.asDiagonal();
}

Vector Clip(ConstVectorRef x, double c) {
  return x.cwiseMax(-c).cwiseMin(c);
}

}  // namespace

Vector LqgSpec::initial_state() const {
  if (s0.size() != 0) return s0;
  return Vector::Constant(state_dim(), -4.0);
}

absl::Status LqgSpec::Validate() const {
  const Eigen::Index n = A.rows();
  const Eigen::Index m = B.cols();
  if (n < 1) {
    return absl::InvalidArgumentError("A: is empty, expected state_dim >= 1");
  }
  CRIRL_RETURN_IF_ERROR(CheckShape(A, n, n, "A", "state_dim", "state_dim"));
  if (m < 1) {
    return absl::InvalidArgumentError(
        "B: has no columns, expected action_dim >= 1");
  }
  CRIRL_RETURN_IF_ERROR(CheckShape(B, n, m, "B", "state_dim", "action_dim"));
  CRIRL_RETURN_IF_ERROR(CheckShape(Q, n, n, "Q", "state_dim", "state_dim"));
  CRIRL_RETURN_IF_ERROR(CheckSymmetricSemidefinite(Q, "Q", /*definite=*/false));
  CRIRL_RETURN_IF_ERROR(CheckShape(R, m, m, "R", "action_dim", "action_dim"));
  CRIRL_RETURN_IF_ERROR(CheckSymmetricSemidefinite(R, "R", /*definite=*/true));
  if (!(noise_std >= 0.0) || !std::isfinite(noise_std)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "noise_std: ", noise_std, " is not a non-negative finite number"));
  }
  CRIRL_RETURN_IF_ERROR(CheckDiscount(gamma));
  CRIRL_RETURN_IF_ERROR(CheckPositive(horizon, "horizon"));
  CRIRL_RETURN_IF_ERROR(CheckClip(action_clip, "action_clip"));
  CRIRL_RETURN_IF_ERROR(CheckClip(state_clip, "state_clip"));
  if (s0.size() != 0) {
    if (s0.size() != n) {
      return absl::InvalidArgumentError(absl::StrCat(
          "s0: has size ", s0.size(), ", expected state_dim = ", n));
    }
    for (Eigen::Index i = 0; i < n; ++i) {
      if (!std::isfinite(s0(i)) || std::abs(s0(i)) > state_clip) {
        return absl::InvalidArgumentError(
            absl::StrCat("s0[", i, "]: ", s0(i),
                         " is not finite or outside [-state_clip, state_clip]"));
      }
    }
  } else if (4.0 > state_clip) {
    return absl::InvalidArgumentError(absl::StrCat(
        "s0: the default initial state -4 is outside [-state_clip, state_clip]"
        " with state_clip = ",
        state_clip));
  }
  return absl::OkStatus();
}

namespace {

LqgSpec DiagonalSpec(int32_t n) {
  LqgSpec spec;
  spec.A = Matrix::Identity(n, n);
  spec.B = Matrix::Identity(n, n);
  spec.Q = 0.9 * Matrix::Identity(n, n);
  spec.R = 0.9 * Matrix::Identity(n, n);
  spec.noise_std = std::sqrt(0.1);  // lambda^2 = 0.1
  spec.gamma = 0.99;
  spec.horizon = 100;
  spec.s0 = Vector::Constant(n, -4.0);
  spec.action_clip = 8.0;
  spec.state_clip = 10.0;
  return spec;
}

}  // namespace

LqgSpec Spec1D() { return DiagonalSpec(1); }

LqgSpec Spec2DIndependent() { return DiagonalSpec(2); }

LqgSpec Spec2DCoupled() {
  LqgSpec spec = DiagonalSpec(2);
  spec.A << 1.0, 0.5,  //
      0.5, 1.0;
  return spec;
}

absl::Status RiccatiOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckPositiveFinite(tolerance, "tolerance"));
  CRIRL_RETURN_IF_ERROR(CheckPositive(max_iterations, "max_iterations"));
  return absl::OkStatus();
}

absl::StatusOr<RiccatiSolution> SolveRiccati(const LqgSpec& spec,
                                             const RiccatiOptions& options) {
  CRIRL_RETURN_IF_ERROR(spec.Validate());
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const Matrix& A = spec.A;
  const Matrix& B = spec.B;
  const double g = spec.gamma;

  // Value iteration on the quadratic value function: the Riccati difference
  // equation (B.9) with the discount, run from P_0 = Q. Each iterate is the
  // value matrix of the k-step problem, so P_k is monotone and converges to
  // the ARE solution when the discounted system is stabilisable.
  // R + gamma B^T P B is PD (R is PD, P PSD), so LDLT is safe.
  RiccatiSolution result;
  Matrix P = spec.Q;
  for (int32_t k = 1; k <= options.max_iterations; ++k) {
    const Matrix bpb = spec.R + g * B.transpose() * P * B;
    const Matrix bpa = B.transpose() * P * A;
    const Matrix gain = -g * bpb.ldlt().solve(bpa);  // K = -g (..)^{-1} B^T P A
    // P = Q + g A^T P A - g^2 A^T P B (R + g B^T P B)^{-1} B^T P A
    //   = Q + g A^T P A + g A^T P B K   (with K as above).
    Matrix next = spec.Q + g * A.transpose() * P * A +
                  g * bpa.transpose() * gain;
    next = 0.5 * (next + next.transpose());
    if (!next.allFinite()) {
      return absl::FailedPreconditionError(absl::StrCat(
          "Riccati iteration diverged (non-finite values) after ", k,
          " iterations: is (sqrt(gamma) A, sqrt(gamma) B) stabilisable?"));
    }
    result.residual = (next - P).cwiseAbs().maxCoeff();
    result.iterations = k;
    P = std::move(next);
    const double scale = std::max(1.0, P.cwiseAbs().maxCoeff());
    if (result.residual <= options.tolerance * scale) {
      result.P = P;
      const Matrix final_bpb = spec.R + g * B.transpose() * P * B;
      result.K = -g * final_bpb.ldlt().solve(B.transpose() * P * A);
      return result;
    }
  }
  return absl::FailedPreconditionError(absl::StrCat(
      "Riccati iteration did not converge within max_iterations = ",
      options.max_iterations, ": last residual ", result.residual,
      " (is (sqrt(gamma) A, sqrt(gamma) B) stabilisable?)"));
}

absl::StatusOr<Matrix> OptimalGain(const LqgSpec& spec,
                                   const RiccatiOptions& options) {
  CRIRL_ASSIGN_OR_RETURN(RiccatiSolution solution, SolveRiccati(spec, options));
  return std::move(solution.K);
}

Vector ClipAction(const LqgSpec& spec, ConstVectorRef action) {
  return Clip(action, spec.action_clip);
}

double Reward(const LqgSpec& spec, ConstVectorRef state, ConstVectorRef action) {
  const Vector a = ClipAction(spec, action);
  return -state.dot(spec.Q * state) - a.dot(spec.R * a);
}

Vector NextState(const LqgSpec& spec, ConstVectorRef state,
                 ConstVectorRef action, ConstVectorRef noise) {
  const Vector a = ClipAction(spec, action);
  return Clip(spec.A * state + spec.B * a + noise, spec.state_clip);
}

absl::Status SamplingOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckPositive(num_episodes, "num_episodes"));
  return absl::OkStatus();
}

absl::StatusOr<ContinuousDataset> SampleEpisodes(
    const LqgSpec& spec, ConstMatrixRef K, ConstMatrixRef Sigma,
    const SamplingOptions& options) {
  CRIRL_RETURN_IF_ERROR(spec.Validate());
  CRIRL_RETURN_IF_ERROR(ValidatePolicy(spec, K, Sigma));
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const int32_t n = spec.state_dim();
  const int32_t m = spec.action_dim();
  const Matrix factor = CovarianceFactor(Sigma);

  ContinuousDataset dataset;
  dataset.state_dim = n;
  dataset.action_dim = m;
  dataset.gamma = spec.gamma;
  dataset.episodes.resize(options.num_episodes);

  NormalSource normal(options.seed);
  Vector xi(m), eta(n);
  for (ContinuousEpisode& episode : dataset.episodes) {
    episode.states.resize(spec.horizon, n);
    episode.actions.resize(spec.horizon, m);
    episode.rewards.resize(spec.horizon);
    episode.terminated = false;
    Vector s = spec.initial_state();
    for (int32_t t = 0; t < spec.horizon; ++t) {
      for (int32_t i = 0; i < m; ++i) xi(i) = normal.Next();
      for (int32_t i = 0; i < n; ++i) eta(i) = spec.noise_std * normal.Next();
      // a_t = K s_t + xi_t, xi_t ~ N(0, Sigma)  (5.3); recorded unclipped.
      const Vector a = K * s + factor * xi;
      episode.states.row(t) = s.transpose();
      episode.actions.row(t) = a.transpose();
      episode.rewards(t) = Reward(spec, s, a);
      s = NextState(spec, s, a, eta);
    }
  }
  return dataset;
}

absl::StatusOr<double> ExpectedReturn(const LqgSpec& spec, ConstMatrixRef K,
                                      ConstMatrixRef Sigma) {
  CRIRL_RETURN_IF_ERROR(spec.Validate());
  CRIRL_RETURN_IF_ERROR(ValidatePolicy(spec, K, Sigma));
  const int32_t n = spec.state_dim();
  const Matrix closed_loop = spec.A + spec.B * K;  // M = A + B K
  const Matrix krk = K.transpose() * spec.R * K;
  // Per-step covariance injected into the state: B Sigma B^T + lambda^2 I.
  const Matrix injected =
      spec.B * Sigma * spec.B.transpose() +
      spec.noise_std * spec.noise_std * Matrix::Identity(n, n);
  // The action noise's own cost E[xi^T R xi] = tr(R Sigma), every step.
  const double action_noise_cost = (spec.R * Sigma).trace();

  Vector mean = spec.initial_state();
  Matrix cov = Matrix::Zero(n, n);
  double discount = 1.0;
  double value = 0.0;
  for (int32_t t = 0; t < spec.horizon; ++t) {
    // E[s^T Q s] + E[a^T R a] with s ~ (mean, cov), a = K s + xi.
    const double cost = mean.dot((spec.Q + krk) * mean) +
                        ((spec.Q + krk) * cov).trace() + action_noise_cost;
    value -= discount * cost;
    discount *= spec.gamma;
    mean = closed_loop * mean;
    cov = closed_loop * cov * closed_loop.transpose() + injected;
  }
  if (!std::isfinite(value)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "K: the expected return overflows (", value,
        "): the closed loop A + B K is too unstable for the horizon"));
  }
  return value;
}

}  // namespace crirl::lqg
