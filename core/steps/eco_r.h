// Expert's COmpatible Reward features (ECO-R), thesis 4.4 and Alg. 4.1
// steps 4-5: Psi = orth(A Phi) with
//   model-free  A = I - pi_tilde            (4.14, reward shaping with V^pi)
//   model-based A = I - gamma P_hat pi      (4.12, P_hat from (5.2))
// restricted to the visited pairs D.
#ifndef CRIRL_CORE_STEPS_ECO_R_H_
#define CRIRL_CORE_STEPS_ECO_R_H_

#include <cstdint>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/finite/trajectory.h"
#include "core/finite/visited_pairs.h"

namespace crirl {

enum class EcoRMode { kModelFree, kModelBased };
std::string_view EcoRModeName(EcoRMode mode);
absl::StatusOr<EcoRMode> ParseEcoRMode(std::string_view name);

struct EcoROptions {
  EcoRMode mode = EcoRMode::kModelFree;
  // Singular values of A Phi above relative_tolerance * max(sigma_max,
  // ||A||_1) span Psi.
  // Measured on Taxi (docs/algorithm.md): the kept spectrum ends near 4e-3
  // relative, the null directions of A (fully visited states) sit at <= 2e-8
  // because Phi is itself exact only to the ECO-Q tolerance.
  double relative_tolerance = 1e-6;
  absl::Status Validate() const;
};

struct EcoRSummary {
  EcoRMode mode = EcoRMode::kModelFree;
  int32_t input_dimension = 0;  // columns of Phi
  int32_t dimension = 0;        // p, columns of Psi
  double relative_tolerance = 0.0;
  double absolute_threshold = 0.0;
  Vector singular_values;       // of A Phi, decreasing
  // Model-based only: pairs whose successor counts were all unknown
  // (truncated last steps), for which the row of A is the identity.
  int32_t pairs_without_transitions = 0;
  double seconds = 0.0;
};

struct EcoRResult {
  Matrix psi;  // |D| x p, orthonormal columns
  EcoRSummary summary;
};

// (4.14): row (s, a) of pi_tilde holds pi(a'|s) at every visited (s, a').
// `pi` is the num_states x num_actions policy table.
SparseMatrix ModelFreeShapingOperator(const VisitedPairs& pairs, ConstMatrixRef pi);

// (4.12) with P_hat of (5.2): row (s, a) holds
// -gamma P_hat(s'|s, a) pi(a'|s') at every visited (s', a'), plus the identity.
// Transitions are counted between consecutive steps of an episode; the last
// step of a terminated episode moves to the absorbing state (outside D, zero
// value) and counts in the denominator; the last step of a truncated episode
// has no known successor and is not counted. `rows_without_transitions`
// (optional) receives the number of pairs with no counted transition.
SparseMatrix ModelBasedBellmanOperator(const VisitedPairs& pairs,
                                       const FiniteDataset& dataset, ConstMatrixRef pi,
                                       int32_t* rows_without_transitions = nullptr);

// Psi = orth(A Phi) by SVD. With `progress` set the SVD (O(|D| p^2), seconds
// for thousands of pairs, no callback inside) runs on a thread of its own
// (core/base/abandonable_call.h) while `progress` is polled every 20 ms;
// CancelledError as soon as it asks to stop.
absl::StatusOr<EcoRResult> ComputeEcoR(const SparseMatrix& op, ConstMatrixRef phi,
                                       const EcoROptions& options = {},
                                       const ProgressCallback& progress = {});

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_ECO_R_H_
