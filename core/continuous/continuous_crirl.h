// CR-IRL on continuous data (thesis 4.3.3, 5.3, 5.4): every visited sample is
// a "pair" with its discounted occupancy; ECO-Q, model-free ECO-R, Hessians
// and selection as in the finite core; the reward over the samples is
// extended to unseen (s, a) by the kNN model of core/continuous/knn_reward.h.
//
// The model-free shaping step (4.14) needs V^pi(s_j) = E_{a ~ pi(.|s_j)}
// Q(s_j, a) at each sample's state, but each state was visited once. We
// estimate it from the k_S samples nearest in state space with
// self-normalised importance weights
//   w_ji  propto  K_S(s_j, s_i) * pi(a_i | s_j) / pi(a_i | s_i),
// (Gaussian kernel in state space times the ratio that turns neighbour i's
// action, drawn at s_i, into a draw at s_j), normalised over i in N(j).
// Row j of pi_tilde holds w_j. The kernel's bandwidth h is chosen by
// ValueBandwidthRule (docs/algorithm.md and docs/results.md measure the
// rules on 1D LQG). The thesis authors' estimator is available as
// ValueEstimator::kAuthors: w_ji propto pi(a_i | s_i) over the k_S nearest
// samples (j included), row-normalised. (Their code normalised by columns,
// a bug; docs/algorithm.md.)
#ifndef CRIRL_CORE_CONTINUOUS_CONTINUOUS_CRIRL_H_
#define CRIRL_CORE_CONTINUOUS_CONTINUOUS_CRIRL_H_

#include <concepts>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/continuous/absorbing_reward.h"
#include "core/continuous/continuous_dataset.h"
#include "core/continuous/gaussian_policy.h"
#include "core/continuous/knn_reward.h"
#include "core/steps/eco_q.h"
#include "core/steps/bootstrap.h"
#include "core/steps/eco_r.h"
#include "core/steps/reward_selection.h"
#include "core/steps/summary.h"

namespace crirl {

enum class ValueEstimator {
  kKernelImportance,  // K_S(s_j, s_i) pi(a_i|s_j) / pi(a_i|s_i) (module comment)
  kAuthors,           // pi(a_i | s_i), row-normalised over the k_S nearest
};
// "kernel-importance" | "authors".
std::string_view ValueEstimatorName(ValueEstimator e);
absl::StatusOr<ValueEstimator> ParseValueEstimator(std::string_view name);

// How K_S's bandwidth is chosen when value_bandwidth = 0.
enum class ValueBandwidthRule {
  // One h for all samples: the median over samples of the distance to the
  // k_S-th neighbour. In the sparse tails of the state distribution a
  // sample's neighbours are many h away and its row collapses onto itself
  // (V(s_j) = Q(s_j, a_j)); measured on 1D LQG, this did not change how well
  // the recovered reward teaches REINFORCE (docs/results.md).
  kMedianNeighbour,
  // Per sample j (a "balloon" kernel): h_j = the distance to its own k_S-th
  // neighbour, so every row spreads its weight over its neighbours.
  kAdaptive,
  // One h from the data's scale, Silverman's rule of thumb for a Gaussian
  // kernel: h = sigma (4 / ((d + 2) n))^(1 / (d + 4)), sigma the pooled
  // standard deviation of the states, d the state dimension, n the samples.
  kStateScale,
};
// "median" | "adaptive" | "scale".
std::string_view ValueBandwidthRuleName(ValueBandwidthRule r);
absl::StatusOr<ValueBandwidthRule> ParseValueBandwidthRule(std::string_view name);

// The policy model whose score, log-density and log-Hessian drive ECO-Q
// (4.9), the V estimate of the shaping step (4.14) and the policy Hessian
// (2.39).
enum class ContinuousPolicyModel {
  kGaussianLinear,  // a ~ N(K s, Sigma), thesis 5.3 (B.4)
  kGaussianRbf,     // a ~ N(w^T phi(s), sigma^2), thesis 5.4, eq. (5.8) (B.6)
};
// "linear" | "rbf".
std::string_view ContinuousPolicyModelName(ContinuousPolicyModel m);
absl::StatusOr<ContinuousPolicyModel> ParseContinuousPolicyModel(std::string_view name);

// The Gaussian RBF features of eq. (5.8): phi_i(s) = exp(-width ||s - c_i||^2)
// with the centres c_i on a regular grid (GaussianRbfPolicy::GridCentres) of
// centres_per_dim points per state dimension, num_centres =
// centres_per_dim^state_dim, plus the constant feature when `bias` is set.
struct RbfPolicyOptions {
  int32_t centres_per_dim = 5;  // >= 1 (thesis 5.4: 40)
  // The grid's range per state dimension (state_dim entries each, lower <=
  // upper); both empty (the default) = the data's min / max per dimension.
  // Thesis 5.4: lower (-4, -3), upper (4, 3).
  Vector lower, upper;
  // delta > 0 (thesis 5.4: 0.01); 0 (the default) = 1 / (2 h^2) with h the
  // largest grid spacing over the dimensions ((upper - lower) / (N - 1);
  // for N = 1 the largest range; 1 when every range is 0), so that
  // neighbouring features overlap at exp(-1/2) along that axis.
  double width = 0.0;
  bool bias = false;
  // Refuse more centres than this (the n x k feature matrix and the k x k
  // per-episode Hessian terms grow with it): InvalidArgument.
  int64_t max_centres = 4096;
  absl::Status Validate() const;  // errors name "rbf.<field>"
};

struct ContinuousCrIrlOptions {
  ContinuousPolicyModel policy = ContinuousPolicyModel::kGaussianLinear;
  // Policy noise: Sigma of the linear policy (thesis 5.3, B.4), and for the
  // RBF policy the 1 x 1 sigma^2 (thesis 5.4: 0.01). Empty = identity.
  Matrix covariance;
  GainStructure gain = GainStructure::kFull;  // linear policy only
  RbfPolicyOptions rbf;                       // RBF policy only
  // User-given theta (vec(K) for the linear policy, w for the RBF policy;
  // skips behavioural cloning).
  std::optional<Vector> theta;
  double bc_ridge = 0.0;  // ridge of the closed-form ML fit (B.7)
  EcoQOptions eco_q;
  EcoROptions eco_r;      // model-free only on continuous data
  // The V estimate of the shaping step (see above).
  ValueEstimator value_estimator = ValueEstimator::kKernelImportance;
  int32_t value_neighbors = 10;
  double value_bandwidth = 0.0;  // > 0: this h for every sample; 0: value_bandwidth_rule
  // The median rule stays the default: docs/results.md ("V estimate study")
  // measured no difference between the rules and the authors' estimator.
  ValueBandwidthRule value_bandwidth_rule = ValueBandwidthRule::kMedianNeighbour;
  SelectionOptions selection;
  // Beyond the thesis (issue 23, core/steps/generalization.h): the reward restricted
  // to a smooth basis before ECO-Q / ECO-R (method none = Alg. 4.1), and the
  // k-fold held-out diagnostic (holdout.folds = 0 turns it off).
  GeneralizeOptions generalize;
  HoldoutOptions holdout;
  KnnRewardOptions knn;   // the extension to unseen pairs (4.3.3, 5.3.3)
  // The reward of transitions that end an episode (core/absorbing_reward.h;
  // no effect on data without a terminated episode).
  AbsorbingRewardOptions absorbing;
  // Reduced (default for tr-proj) or dense path, as in CrIrlOptions.
  SolverPath solver = SolverPath::kAuto;
  EcoRProjectorOptions projector;
  // The dense path is O(n^3) time and O(n^2) memory in the number of
  // samples n; above max_samples it refuses with ResourceExhausted. The
  // reduced path is about linear in n and refuses above max_reduced_samples
  // (1e7 1D LQG samples: about 75 s of CPU and 6 GiB peak RSS,
  // docs/benchmarks.md; the server's memory estimate, server/jobs/
  // job_memory.cc, counts that, so --max_job_memory_mb bounds it first).
  int64_t max_samples = 6000;
  int64_t max_reduced_samples = 10000000;
  // Episode bootstrap intervals at the samples (issue 25,
  // core/steps/bootstrap.h), as in CrIrlOptions.
  BootstrapOptions bootstrap;
  absl::Status Validate() const;
};

struct ContinuousCrIrlResult {
  Vector theta;
  // The RBF policy of the run (its centres and widths), when policy =
  // kGaussianRbf: with theta it is the behavioural-cloning policy.
  std::optional<GaussianRbfPolicy> rbf_policy;
  Vector reward;                        // over the samples, unit norm
  // Set on success (empty only for ContinuousSolveOutput::kRewardOnly).
  std::optional<KnnRewardModel> model;
  // Bandwidth used by the V estimate (for kAdaptive the median of the
  // per-sample bandwidths; 0 for kAuthors, which has no kernel).
  double value_bandwidth = 0.0;
  // Estimated policy Hessian (2.39, same estimator and data) of the reward
  // scaled to [0, 1] over the samples, the convention of thesis Table 5.3,
  // and of the data's own reward (e.g. the true LQG reward), scaled the same
  // way, when the episodes carry one. Eigenvalues, increasing.
  Vector scaled_reward_hessian_eigenvalues;
  std::optional<Vector> data_reward_hessian_eigenvalues;
  CrIrlSummary summary;  // num_pairs = samples; finite-only fields stay 0
  // Over the samples (the model's support, in its order), when
  // options.bootstrap.replicates > 0.
  std::optional<BootstrapIntervals> bootstrap;
};

// pi_tilde of the module comment, the V estimate of the shaping step
// Psi = (I - pi_tilde) Phi (eq. 4.14 with V(s_j) = sum_i pi_tilde_ji Q(s_i, a_i)),
// as a sparse n x n matrix whose rows sum to 1, for the samples (states,
// actions) (n rows each) under the policy with parameters theta. Uses
// options.value_estimator, value_neighbors, value_bandwidth and
// value_bandwidth_rule; *bandwidth_used (nullable) as in the result.
// Exposed for tests. InvalidArgument on shapes that do not match the policy.
// Policy: GaussianLinearPolicy, or GaussianRbfPolicy (scalar actions:
// log pi(a_i | s_j) from eq. (5.8)); defined for those two in the .cc.
template <typename Policy>
  requires std::same_as<Policy, GaussianLinearPolicy> || std::same_as<Policy, GaussianRbfPolicy>
absl::StatusOr<SparseMatrix> ValueAveragingOperator(const Policy& policy, ConstVectorRef theta,
                                                    ConstMatrixRef states, ConstMatrixRef actions,
                                                    const ContinuousCrIrlOptions& options,
                                                    double* bandwidth_used);

// The RBF policy that SolveContinuous uses for `states` (n x state_dim):
// the grid of options.rbf over its range (default the states' min / max),
// width options.rbf.width (or its default), variance options.covariance
// (1 x 1, empty = 1). InvalidArgument naming "rbf.<field>" or "covariance".
absl::StatusOr<GaussianRbfPolicy> BuildRbfPolicy(const ContinuousCrIrlOptions& options,
                                                 ConstMatrixRef states);

// Errors: InvalidArgument for bad data/options (naming the field),
// ResourceExhausted above max_samples (dense) / max_reduced_samples (reduced), FailedPrecondition when no reward can
// be selected, Cancelled when `progress` returns false.
// With options.bootstrap.replicates > 0, the full-data solve is followed by
// the episode bootstrap (core/steps/bootstrap.h; core/continuous/
// continuous_bootstrap.cc): result.bootstrap holds the intervals at the
// samples.
absl::StatusOr<ContinuousCrIrlResult> SolveContinuous(const ContinuousDataset& dataset,
                                                      const ContinuousCrIrlOptions& options,
                                                      const ProgressCallback& progress = {});

// What SolveContinuousWithoutBootstrap computes. kRewardOnly stops once the
// reward over the samples is selected: no "diagnostics" phase (the Hessian
// eigenvalues of the result), no kNN extension (result.model stays empty),
// no terminal rewards and no held-out diagnostic. The reward, theta, the
// value bandwidth and the summary's phases up to "select" are those of the
// full solve, bit for bit. It is what a bootstrap replicate needs (its
// reward at the samples) and nothing more.
enum class ContinuousSolveOutput { kFull, kRewardOnly };

// SolveContinuous on the full data only (options.bootstrap is not run); with
// kRewardOnly, what each bootstrap replicate runs.
absl::StatusOr<ContinuousCrIrlResult> SolveContinuousWithoutBootstrap(
    const ContinuousDataset& dataset, const ContinuousCrIrlOptions& options,
    const ProgressCallback& progress = {},
    ContinuousSolveOutput output = ContinuousSolveOutput::kFull);

// The interval-valued kNN-extended reward (issue 25): the model's extension
// (Evaluate / EvaluateTransitions, 4.3.3) applied to the support points'
// lower and upper bootstrap ends (`bootstrap` of the model's result; a
// support point no replicate visited keeps its own value). The extension is
// a convex combination of support values with weights that depend on the
// query and the support positions only, and the penalised form (5.3.3) is
// monotone in it when normalised by the model's own r_min / r_max, so the
// result bounds the extension of every support reward inside the
// intervals. `ends` empty = every transition continues. InvalidArgument as
// KnnRewardModel::EvaluateTransitions, or "bootstrap" when its size is not
// the model's support size.
struct RewardInterval {
  Vector lower, upper;
};
absl::StatusOr<RewardInterval> EvaluateRewardInterval(const KnnRewardModel& model,
                                                      const BootstrapIntervals& bootstrap,
                                                      ConstMatrixRef states, ConstMatrixRef actions,
                                                      std::span<const TransitionEnd> ends = {});

}  // namespace crirl

#endif  // CRIRL_CORE_CONTINUOUS_CONTINUOUS_CRIRL_H_
