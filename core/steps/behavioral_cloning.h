// Behavioural cloning of the expert's eps-Boltzmann policy: maximum
// likelihood, thesis eq. (4.4), with an L2 penalty.
//
//   maximise  L(theta) = (1 / W) sum_j w_j log pi_theta(a_j | s_j)
//                        - (l2 / 2) ||theta||^2
//
// over weighted (state, action) samples (W = sum of weights). On separable
// (deterministic-expert) data the unregularised maximiser is at infinity: the
// softmax saturates, visited-pair scores shrink to ~1e-10 and every later
// CR-IRL step works on round-off (docs/algorithm.md, "BC default").
// The default l2 = 1e-4 keeps the fit finite and well conditioned.
#ifndef CRIRL_CORE_STEPS_BEHAVIORAL_CLONING_H_
#define CRIRL_CORE_STEPS_BEHAVIORAL_CLONING_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/trajectory.h"

namespace crirl {

struct BcOptions {
  double l2 = 1e-4;                 // penalty on the mean log-likelihood; >= 0
  int32_t max_iterations = 200;     // Newton iterations
  double gradient_tolerance = 1e-9;  // stop when ||grad L||_inf below this
  int32_t max_cg_iterations = 500;  // inner conjugate-gradient iterations
  // Where Newton starts (size policy.num_params(); empty = zero). The
  // bootstrap's replicates (core/steps/bootstrap.h) start at the full data's
  // theta: the same objective, fewer iterations (docs/benchmarks.md).
  Vector initial_theta;
  absl::Status Validate() const;
};

struct WeightedPair {
  int32_t state = 0;
  int32_t action = 0;
  double weight = 1.0;
};

struct BcSummary {
  double objective = 0.0;            // L(theta) at the solution
  double mean_log_likelihood = 0.0;  // without the penalty
  double mean_taken_probability = 0.0;  // weighted mean of pi(a_j | s_j)
  double gradient_norm = 0.0;        // ||grad L||_inf at the solution
  double theta_norm = 0.0;
  int32_t iterations = 0;
  int64_t cg_iterations = 0;         // conjugate-gradient steps, over all iterations
  bool converged = false;
  int64_t num_samples = 0;
  double seconds = 0.0;
};

struct BcResult {
  Vector theta;
  BcSummary summary;
};

// Fits theta by damped Newton-CG with Hessian-vector products in Kronecker
// form (no k x k matrix), starting from options.initial_theta (zero when
// empty). InvalidArgument for empty or
// out-of-range samples or negative weights. `progress` (phase "bc") is
// polled every Newton and CG iteration; CancelledError if it asks to stop.
absl::StatusOr<BcResult> FitBoltzmann(const BoltzmannPolicy& policy,
                                      const std::vector<WeightedPair>& samples,
                                      const BcOptions& options = {},
                                      const ProgressCallback& progress = {});

// Every step of every episode as a unit-weight sample.
std::vector<WeightedPair> SamplesFromDataset(const FiniteDataset& dataset);

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_BEHAVIORAL_CLONING_H_
