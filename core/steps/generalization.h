// Continuous CR-IRL beyond the thesis (issue 23): rewards that generalise
// past their samples, and a held-out check of whether they do.
//
// Alg. 4.1 on continuous data (thesis 4.3.3) gives every sample its own free
// Q value: the ECO-Q condition (4.10) is d linear equations on n unknowns and
// the ECO-R space (4.14) has about n - d dimensions, so the second-order
// criterion (4.19) can pick a reward that fits the sampling noise of the n
// points (docs/results.md, "The V estimate of the continuous shaping step").
// A Generalization restricts the reward to the span of m << n smooth
// features B(s, a) before the first- and second-order steps:
//
//   kQBasis: Q = B w. ECO-Q (4.10) within the basis: sum_j delta_j
//     grad log pi(a_j|s_j) B_j w = 0, i.e. w in null(C), C = S^T diag(delta) B
//     (d x m). ECO-R by the model-free shaping of (4.14):
//     Psi = (I - pi_tilde) B null(C), pi_tilde the V estimate of
//     continuous_crirl.h.
//   kRewardBasis: R = B u directly, with the first-order condition on the
//     reward: the G(PO)MDP gradient (2.36 with reward-to-go, per-step
//     baseline) G u = 0, G (d x m) of ScoreToGoGradient; Psi = B null(G).
//
// Both then select within span(Psi) by the chosen criterion (4.17)-(4.19).
// The features are Gaussian RBFs over z = (standardised state, whitened
// action residual L^{-1}(a - mu_theta(s))): in those coordinates the
// expert's samples form a blob whatever the policy noise (a line in (s, a)
// when sigma^2 is small), so isotropic RBFs resolve the action direction.
// Centres: farthest-point sampling of m samples in z; width: the median
// distance from a centre to its nearest other centre.
//
// kScaledExtension keeps Alg. 4.1's reward over the samples and changes
// only its extension to unseen pairs (4.3.3, 5.3.3): the kNN kernel's
// bandwidths are taken from the data instead of the thesis's fixed
// sigma_S = sigma_A = sigma_p = 4: sigma_S = the states' pooled standard
// deviation, sigma_A = sigma_p = the policy's action noise (sqrt of the mean
// diagonal of Sigma; the RBF policy's sigma). Only bandwidths left at the
// thesis's default (4) are replaced: a value the caller chose is kept. With sigma_A = 4 and an
// action noise of 0.1 (1D LQG, sigma^2 = 0.01) the nearest samples of a
// learner's pair are chosen by their state alone, so the extension forgets
// how the reward varies with the action (docs/results.md measures this).
// kQBasisScaled / kRewardBasisScaled combine a basis with that extension.
//
// kNone is Alg. 4.1 as the thesis writes it.
#ifndef CRIRL_CORE_STEPS_GENERALIZATION_H_
#define CRIRL_CORE_STEPS_GENERALIZATION_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"

namespace crirl {

enum class Generalization {
  kNone,
  kQBasis,
  kRewardBasis,
  kScaledExtension,
  kQBasisScaled,
  kRewardBasisScaled,
};
// "none" | "q-basis" | "reward-basis" | "scaled-knn" | "q-basis-scaled" |
// "reward-basis-scaled".
std::string_view GeneralizationName(Generalization g);
absl::StatusOr<Generalization> ParseGeneralization(std::string_view name);
// The basis part of g: kNone, kQBasis or kRewardBasis.
Generalization BasisOf(Generalization g);
// Whether g sets the extension's bandwidths from the data.
bool ScalesExtension(Generalization g);

struct GeneralizeOptions {
  // The default by measurement (docs/results.md, "Rewards that generalise"):
  // scaled-knn kept 20 / 20 fresh 1D LQG data sets per variance within the
  // true reward's |k - k*| + 0.05; kNone reproduces the thesis.
  Generalization method = Generalization::kScaledExtension;
  // m, the number of RBF features (capped at the number of samples), >= 1.
  int32_t basis_size = 25;
  // RBF bandwidth in z units (> 0); 0 = the median nearest-centre distance.
  double basis_width = 0.0;
  absl::Status Validate() const;  // errors name "generalize.<field>"
};

struct GeneralizationSummary {
  Generalization method = Generalization::kNone;
  int32_t basis_size = 0;   // m used
  double basis_width = 0.0; // RBF bandwidth used (z units)
  int32_t constraint_rank = 0;  // rank of C (q-basis) or G (reward-basis)
  int32_t dimension = 0;        // dim span(Psi) after the first-order step
  // The extension's bandwidths when ScalesExtension (0 otherwise).
  double extension_state_bandwidth = 0.0;
  double extension_action_bandwidth = 0.0;
};

// The held-out diagnostic (issue 23, part 3): K folds over trajectories
// (episode e in fold e mod K). For each fold the solve runs on the other
// K - 1 folds with the expert's ML parameter theta of the full data; its
// reward, scaled to [0, 1] over its training samples, is evaluated on the
// held-out trajectories through its kNN extension. The policy gradient
// (2.36, optimal scalar baseline) and Hessian (2.39) of that reward at theta
// are estimated on the held-out trajectories and on the training ones; both
// are averaged over the folds. The held-out quadratic model's optimum is
// theta + step, step = -H^{-1} g (when H is negative definite).
struct HoldoutOptions {
  int32_t folds = 2;        // K >= 2; 0 = no diagnostic
  // The verdict says "is at" when the held-out Hessian is negative definite
  // and ||step|| <= tolerance * max(1, ||theta||).
  double tolerance = 0.1;
  absl::Status Validate() const;  // errors name "holdout.<field>"
};

struct HoldoutDiagnostic {
  int32_t folds = 0;
  // False when it could not run (too few episodes for the folds, or a
  // fold's solve failed): the verdict then says why, the vectors are empty.
  bool available = true;
  Vector in_sample_gradient;             // d, mean over folds
  Vector heldout_gradient;               // d
  Vector in_sample_hessian_eigenvalues;  // increasing
  Vector heldout_hessian_eigenvalues;    // increasing
  bool heldout_negative_definite = false;
  Vector heldout_step;                   // -H^{-1} g (empty unless negative definite)
  double heldout_step_norm = 0.0;        // inf unless negative definite
  double tolerance = 0.0;                // the absolute tolerance used
  bool optimum_at_expert = false;
  std::string verdict;                   // one line
};

// Fills heldout_negative_definite, heldout_step(_norm), optimum_at_expert
// and verdict from the averaged gradients / Hessians (held-out H given as a
// matrix) and theta.
void FinishHoldoutDiagnostic(ConstMatrixRef heldout_hessian, ConstVectorRef theta,
                             double relative_tolerance, HoldoutDiagnostic* d);

// The RBF features of the module comment: z is n x dz (rows = samples),
// B is n x m. Centres by farthest-point sampling from the sample nearest the
// mean of z (ties to the lowest index), so B is deterministic. *width_used
// receives the bandwidth. InvalidArgument for n = 0 or a bad option.
absl::StatusOr<Matrix> RbfFeatures(ConstMatrixRef z, const GeneralizeOptions& options,
                                   double* width_used);

// Columns of an orthonormal basis of null(c) (c is r x m): m x (m - rank),
// rank by singular values above 1e-10 * the largest (c = 0: identity).
// *rank (nullable) receives the rank.
Matrix NullSpace(ConstMatrixRef c, int32_t* rank);

// An orthonormal basis of span(a) (n x p): the left singular vectors with
// singular values above 1e-10 * the largest.
Matrix OrthonormalSpan(ConstMatrixRef a);

// The G(PO)MDP gradient (2.36 with the reward-to-go form) as a matrix over
// reward features: column i = (1/N) sum_e sum_t gamma^t (B_{e,t,i} - b_{t,i})
// G_{e,t}, G_{e,t} = sum_{t' <= t} grad log pi(a_t'|s_t') the cumulative score,
// b_t the mean of B over the episodes that reach step t (a per-step baseline,
// unbiased because E[G_{e,t}] = 0). scores is n x d (rows in episode order),
// episode_lengths sums to n, features n x m. Result d x m.
Matrix ScoreToGoGradient(ConstMatrixRef scores, const std::vector<int64_t>& episode_lengths,
                         double gamma, ConstMatrixRef features);

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_GENERALIZATION_H_
