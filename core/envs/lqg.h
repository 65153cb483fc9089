// The Linear-Quadratic Gaussian regulator (thesis 5.3, appendix B.5).
//
//   s_{t+1} = clip(A s_t + B clip(a_t) + eta_t, state_clip),
//   eta_t ~ N(0, lambda^2 I),
//   r_t = -s_t^T Q s_t - clip(a_t)^T R clip(a_t),
//
// with clip(x, c) componentwise to [-c, c]. The thesis bounds the spaces to
// S = [-10, 10]^n, A = [-8, 8]^n "for implementation reasons" (5.3): the
// environment clips the action before using it and clips the next state.
//
// Reward convention: r_t depends on the current state s_t and the (clipped)
// action a_t, as in the reward equation at the start of thesis 5.3 (and in
// the authors' code); it is not computed on s_{t+1}.
//
// The expert is the Gaussian policy (5.3): a_t = K s_t + xi_t,
// xi_t ~ N(0, Sigma). SampleEpisodes records the action the policy sampled,
// *before* the environment's clipping: the policy density pi_K(a | s) of
// (B.6), whose score and Hessian CR-IRL uses, is the density of that
// unclipped action. The reward uses the clipped one (the action actually
// applied).
//
// The thesis uses n-dimensional states and actions (B is n x n); this module
// allows any B of shape n x m (m = action dimension).
#ifndef CRIRL_CORE_ENVS_LQG_H_
#define CRIRL_CORE_ENVS_LQG_H_

#include <cstdint>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/continuous/continuous_dataset.h"

namespace crirl::lqg {

struct LqgSpec {
  Matrix A;  // n x n
  Matrix B;  // n x m
  Matrix Q;  // n x n, symmetric positive semidefinite
  Matrix R;  // m x m, symmetric positive definite
  // lambda: the state noise is N(0, lambda^2 I) (thesis 5.3). 0 = no noise.
  double noise_std = 0.0;
  double gamma = 0.99;   // (0, 1]
  int32_t horizon = 100;  // steps per episode
  // Initial state (deterministic). Empty means every component is -4, the
  // thesis's choice (5.3); see initial_state().
  Vector s0;
  // Componentwise bounds |a_i| <= action_clip, |s_i| <= state_clip; either
  // may be +infinity to disable the clipping.
  double action_clip = 8.0;
  double state_clip = 10.0;

  int32_t state_dim() const { return static_cast<int32_t>(A.rows()); }
  int32_t action_dim() const { return static_cast<int32_t>(B.cols()); }
  // s0, or the all -4 vector of size state_dim() when s0 is empty.
  Vector initial_state() const;

  // Shapes as above (n >= 1, m >= 1), finite entries, Q and R symmetric
  // (1e-12 relative), Q PSD and R PD (eigenvalues), noise_std >= 0 finite,
  // gamma in (0, 1], horizon >= 1, clips positive (finite or +inf), s0 empty
  // or of size n, finite and inside the state bounds. InvalidArgument naming
  // the field otherwise, e.g. "B: has 3 rows, expected state_dim = 2".
  absl::Status Validate() const;
};

// Table 5.1 (1D-LQG): a = b = 1, q = r = 0.9, lambda^2 = 0.1 (so
// noise_std = sqrt(0.1)), gamma 0.99, horizon 100, s0 = -4, clips 8 / 10.
// Its discounted optimal gain is k* = -0.61525 (Table 5.1).
LqgSpec Spec1D();

// 2D-LQG case (a) of thesis 5.3.5 / Table 5.4: independent dynamics,
// A = B = I, Q = R = 0.9 I, lambda^2 = 0.1 (two 1D-LQGs in parallel, so
// K* = -0.61525 I with gamma = 0.99; Table 5.4 prints -0.618, the
// undiscounted value of B.5.1).
LqgSpec Spec2DIndependent();

// 2D-LQG case (b) of thesis 5.3.5: "one state influences the other in a
// symmetric manner", Q = R = 0.9 I, lambda^2 = 0.1. The matrices of this
// case are illegible in our copy of Table 5.4, so the coupling is our
// documented choice: A = [[1, 0.5], [0.5, 1]], B = I. K* is then symmetric
// and not diagonal (diagonal ~ -0.674, off-diagonal ~ -0.409 with
// gamma = 0.99), as the thesis requires of case (b).
LqgSpec Spec2DCoupled();

struct RiccatiOptions {
  // Stop when max |P_{k+1} - P_k| <= tolerance * max(1, max |P_{k+1}|).
  double tolerance = 1e-13;
  int32_t max_iterations = 1000000;
  absl::Status Validate() const;
};

struct RiccatiSolution {
  Matrix P;  // n x n, the value matrix: V*(s) = -s^T P s - const
  Matrix K;  // m x n, the optimal gain: a = K s
  int32_t iterations = 0;
  double residual = 0.0;  // last max |P_{k+1} - P_k|
};

// The discounted algebraic Riccati equation (B.10 with the discount folded
// in, i.e. B.10 for sqrt(gamma) A and sqrt(gamma) B):
//   P = Q + gamma A^T P A
//         - gamma^2 A^T P B (R + gamma B^T P B)^{-1} B^T P A,
//   K = -gamma (R + gamma B^T P B)^{-1} B^T P A,
// solved by iterating the Riccati difference equation (B.9) from P_0 = Q to
// a fixed point. Ignores the clipping (the thesis's k* does too).
// FailedPrecondition if the iteration diverges or does not converge within
// max_iterations (e.g. (sqrt(gamma) A, sqrt(gamma) B) not stabilisable).
absl::StatusOr<RiccatiSolution> SolveRiccati(const LqgSpec& spec,
                                             const RiccatiOptions& options = {});
// SolveRiccati(spec, options)->K.
absl::StatusOr<Matrix> OptimalGain(const LqgSpec& spec,
                                   const RiccatiOptions& options = {});

// clip(a, action_clip) componentwise.
Vector ClipAction(const LqgSpec& spec, ConstVectorRef action);
// r = -s^T Q s - clip(a)^T R clip(a). Precondition: sizes n and m.
double Reward(const LqgSpec& spec, ConstVectorRef state, ConstVectorRef action);
// clip(A s + B clip(a) + noise, state_clip). `noise` is the realised eta_t.
Vector NextState(const LqgSpec& spec, ConstVectorRef state,
                 ConstVectorRef action, ConstVectorRef noise);

struct SamplingOptions {
  int32_t num_episodes = 100;
  uint64_t seed = 1;
  absl::Status Validate() const;
};

// Episodes of the Gaussian policy a ~ N(K s, Sigma) (5.3) from
// spec.initial_state(), each exactly spec.horizon steps (the LQG has no
// terminal state: terminated = false). Step t records s_t (n columns), the
// sampled unclipped a_t (m columns) and r_t = Reward(s_t, a_t); gamma is
// spec.gamma. K is m x n; Sigma is m x m symmetric PSD (sigma^2 I in the
// thesis; 0 gives the deterministic policy a = K s).
// Reproducible: one std::mt19937_64 seeded with options.seed for the whole
// dataset, uniforms built by hand from its 64-bit outputs and normals by
// Box-Muller (so no dependence on the standard library's distributions).
// Draw order per step: the m action normals, then the n state-noise normals.
absl::StatusOr<ContinuousDataset> SampleEpisodes(
    const LqgSpec& spec, ConstMatrixRef K, ConstMatrixRef Sigma,
    const SamplingOptions& options);

// Exact expected discounted return of the Gaussian policy a ~ N(K s, Sigma)
// over the finite horizon T = spec.horizon from spec.initial_state(),
//   J = sum_{t=0}^{T-1} gamma^t E[-s_t^T Q s_t - a_t^T R a_t],
// for the linear dynamics WITHOUT clipping, by propagating the state mean
// and covariance: mu_{t+1} = M mu_t, C_{t+1} = M C_t M^T + B Sigma B^T +
// lambda^2 I with M = A + B K, and
//   E[s^T Q s] = mu^T Q mu + tr(Q C),
//   E[a^T R a] = mu^T K^T R K mu + tr(R (K C K^T + Sigma)).
// It equals the mean return of SampleEpisodes when the clipping never binds
// (for the thesis presets with a stabilising K, |a| > 8 or |s| > 10 are many
// standard deviations away). InvalidArgument on bad shapes.
absl::StatusOr<double> ExpectedReturn(const LqgSpec& spec, ConstMatrixRef K,
                                      ConstMatrixRef Sigma);

}  // namespace crirl::lqg

#endif  // CRIRL_CORE_ENVS_LQG_H_
