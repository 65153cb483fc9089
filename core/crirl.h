// CR-IRL, thesis Alg. 4.1: from expert episodes (no reward) to a reward over
// the visited pairs D, completed to a table when |S| and |A| are known. This
// header is the finite driver (SolveFinite); SolveContinuous is in
// core/continuous/continuous_crirl.h. Each step's Options/Summary lives in
// its own header; the drivers string them together and collect the
// summaries in CrIrlSummary (core/steps/summary.h).
//
// Where each step of Alg. 4.1 lives (docs/algorithm.md has the equations);
// "reduced" is the reduced solver path (SolverPath), "continuous" the
// continuous driver where it differs:
//
//   step  what                   file
//   0     theta (BC, 4.4)        steps/behavioral_cloning.h; continuous: continuous/gaussian_policy.h
//         policy model           finite/boltzmann_policy.h; continuous: continuous/gaussian_policy.h
//         scores G (4.9)         steps/policy_hessian.h; continuous: continuous/gaussian_policy.h
//   0-2   expert data, together  steps/expert_policy.h; continuous: continuous/continuous_crirl.cc
//   1-2   D, occupancy delta     finite/visited_pairs.h; continuous: every sample is a pair
//   3     ECO-Q (4.7)            steps/eco_q.h; reduced: steps/eco_r_projector.h
//   4-5   ECO-R (4.14 / 4.12)    steps/eco_r.h; reduced: steps/eco_r_projector.h;
//                                continuous pi_tilde: continuous/continuous_crirl.h
//   6     Hessians (2.39)        steps/policy_hessian.h; reduced: steps/hessian_subspace.h
//   7-8   selection              steps/reward_selection.h; TR-opt / ME-opt: steps/sdp_criteria.h
//   9     completion             steps/reward_completion.h; continuous: continuous/knn_reward.h
//         what a solve reports   steps/summary.h (CrIrlSummary, SolverPath)
//         bootstrap intervals    steps/bootstrap.h (beyond the thesis; both drivers)
//
// Below the steps: core/base (Eigen vocabulary, status macros, progress
// callback, option checks, abandonable calls), core/linalg (the projector's
// sparse LU back ends and SCC search, the DSDP adapter, extreme eigenvalues),
// core/finite and core/continuous (the data and policies of each domain).
#ifndef CRIRL_CORE_CRIRL_H_
#define CRIRL_CORE_CRIRL_H_

#include <cstdint>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/finite/trajectory.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/behavioral_cloning.h"
#include "core/steps/bootstrap.h"
#include "core/steps/eco_q.h"
#include "core/steps/eco_r.h"
#include "core/steps/eco_r_projector.h"
#include "core/steps/reward_completion.h"
#include "core/steps/reward_selection.h"
#include "core/steps/summary.h"

namespace crirl {

// The finite solver's resource defaults (CrIrlOptions below), named so that
// callers estimating a job's memory (server/jobs/job_memory.cc) read the
// same numbers.
inline constexpr int32_t kDefaultMaxDensePairs = 6000;
inline constexpr int64_t kDefaultMaxCachedHessianDoubles = int64_t{1} << 27;  // 1 GiB

struct CrIrlOptions {
  // Policy model: eps-Boltzmann (5.1) over the given state features (one-hot
  // when none are given).
  double eps = 0.0;
  // User-given theta (skips behavioural cloning); size |A| * num_features.
  std::optional<Vector> theta;
  BcOptions bc;
  OccupancyEstimator occupancy = OccupancyEstimator::kStateTimesPolicy;
  EcoQOptions eco_q;
  EcoROptions eco_r;
  SelectionOptions selection;
  CompletionOptions completion;
  SolverPath solver = SolverPath::kAuto;
  EcoRProjectorOptions projector;  // reduced path
  // The dense path refuses more visited pairs than this (ResourceExhausted).
  int32_t max_dense_pairs = kDefaultMaxDensePairs;
  // tr-opt / me-opt and tr-heu with the dense eigensolver: the per-episode
  // k x k Hessian terms M_e are stored while N k^2 doubles stay below this
  // (default 2^27 doubles = 1 GiB) to batch the many Hessians these form;
  // above it, for tr-proj and for tr-heu's Lanczos runs (matrix-free
  // products), Hessians come from the structured estimator
  // (policy_hessian.h).
  int64_t max_cached_hessian_doubles = kDefaultMaxCachedHessianDoubles;
  // Episode bootstrap intervals (issue 25, core/steps/bootstrap.h): with
  // bootstrap.replicates > 0 the solve is re-run on that many resamples of
  // the episodes after the full-data solve, with these same options.
  BootstrapOptions bootstrap;
  absl::Status Validate() const;
};

struct CrIrlResult {
  Vector theta;                      // full parameter vector used
  std::vector<int32_t> pair_state;   // D, sorted by (state, action)
  std::vector<int32_t> pair_action;
  Vector reward;                     // over D, unit norm
  std::optional<Matrix> table;       // |S| x |A|, when both sizes are known
  CrIrlSummary summary;
  // Over D (pair_state / pair_action order), when options.bootstrap.replicates > 0.
  std::optional<BootstrapIntervals> bootstrap;
};

// Runs CR-IRL. `state_features` (num_states x F) may be null: then one-hot
// features over the effective number of states. Errors: InvalidArgument for
// bad data/options (naming the field), FailedPrecondition when the data
// admits no selectable reward, Cancelled when `progress` returns false.
absl::StatusOr<CrIrlResult> SolveFinite(const FiniteDataset& dataset,
                                        const Matrix* state_features,
                                        const CrIrlOptions& options,
                                        const ProgressCallback& progress = {});

}  // namespace crirl

#endif  // CRIRL_CORE_CRIRL_H_
