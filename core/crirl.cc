#include "core/crirl.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/base/enum_names.h"
#include "core/base/status_macros.h"
#include "core/steps/expert_policy.h"
#include "core/steps/policy_hessian.h"

namespace crirl {

absl::Status CrIrlOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(ValidateExpertOptions(*this));
  CRIRL_RETURN_IF_ERROR(eco_q.Validate());
  CRIRL_RETURN_IF_ERROR(eco_r.Validate());
  CRIRL_RETURN_IF_ERROR(selection.Validate());
  CRIRL_RETURN_IF_ERROR(projector.Validate());
  CRIRL_RETURN_IF_ERROR(bootstrap.Validate());
  if (max_dense_pairs < 1) return absl::InvalidArgumentError("max_dense_pairs: must be >= 1");
  if (solver == SolverPath::kReduced && selection.criterion == Criterion::kTraceHeuristic) {
    return absl::InvalidArgumentError(
        "solver: tr-heu filters individual ECO-R basis vectors and needs solver dense (or auto)");
  }
  return absl::OkStatus();
}

namespace {

// What a bootstrap replicate may skip or shortcut because only its reward
// over its own D is read (FiniteBootstrap): the reward is the one the full
// solve of the same data gives (to solver tolerance; tests/core/steps/
// bootstrap_test.cc, ReplicateRewardsEqualFromScratchSolvesOfTheResamples).
struct ReplicateShortcuts {
  // ECO-Q's range from a pivoted QR when it certifies the SVD's rank
  // decision (ComputeScoreRangeByQr), the SVD otherwise.
  bool qr_score_range = false;
  // No diagnostics of the final reward (its Hessian's spectrum, residuals)
  // and no completion to the |S| x |A| table: only D's ids are filled.
  bool reward_only = false;
};

// Alg. 4.1 on the whole dataset (no bootstrap).
absl::StatusOr<CrIrlResult> SolveFiniteOnce(const FiniteDataset& dataset,
                                            const Matrix* state_features,
                                            const CrIrlOptions& options,
                                            const ProgressCallback& progress,
                                            const ReplicateShortcuts& shortcuts = {}) {
  Stopwatch clock;
  CrIrlResult result;
  CrIrlSummary& sum = result.summary;
  // Steps 0-2 (4.2, 4.3.1): the expert's policy, D, occupancy, scores.
  CRIRL_ASSIGN_OR_RETURN(ExpertData data, PrepareExpertData(dataset, state_features, options,
                                                            progress, &clock, &sum.seconds));
  const BoltzmannPolicy& policy = data.expert.policy;
  const VisitedPairs& pairs = data.pairs;
  const Matrix& pi = data.pi;
  const Vector& delta = data.delta;
  const ScoreMatrix& scores = data.scores;
  SummarizeExpertData(dataset, data, &sum);
  sum.num_steps = dataset.NumSteps();
  sum.eps = options.eps;
  sum.occupancy = options.occupancy;
  result.theta = data.expert.theta;
  sum.theta_given = options.theta.has_value();
  sum.num_visited_states = static_cast<int32_t>(pairs.states().size());
  sum.num_fully_visited_states = data.num_fully_visited_states;
  sum.num_active_params = static_cast<int32_t>(scores.active_params.size());

  sum.solver = ResolveSolverPath(options.solver, options.selection.criterion);
  const bool dense = sum.solver == SolverPath::kDense;
  if (dense && sum.num_pairs > options.max_dense_pairs) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "dataset: ", sum.num_pairs, " visited pairs exceed the dense solver's limit "
        "max_dense_pairs = ", options.max_dense_pairs,
        " (O(|D|^3) time, O(|D|^2) memory); use solver reduced"));
  }
  const int32_t rank_bound = data.rank_bound;
  int32_t rows_without_transitions = 0;
  const SparseMatrix op =
      options.eco_r.mode == EcoRMode::kModelFree
          ? ModelFreeShapingOperator(pairs, pi)
          : ModelBasedBellmanOperator(pairs, dataset, pi, &rows_without_transitions);

  // Steps 3-5: ECO-Q and ECO-R, as bases (dense) or as a projector (reduced).
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_q", 0.2, ""}));
  std::optional<EcoRResult> eco_r;
  std::optional<EcoRProjector> projector;
  if (dense) {
    CRIRL_ASSIGN_OR_RETURN(EcoQResult eco_q,
                           ComputeEcoQ(scores.scores, delta, rank_bound, options.eco_q));
    sum.eco_q = eco_q.summary;
    sum.seconds["eco_q"] = clock.Lap();
    CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.35, ""}));
    CRIRL_ASSIGN_OR_RETURN(eco_r, ComputeEcoR(op, eco_q.phi, options.eco_r, progress));
    sum.eco_r = eco_r->summary;
  } else {
    CRIRL_ASSIGN_OR_RETURN(
        ScoreRangeResult range,
        shortcuts.qr_score_range
            ? ComputeScoreRangeByQr(scores.scores, delta, rank_bound, options.eco_q,
                                    policy.num_actions())
            : ComputeScoreRange(scores.scores, delta, rank_bound, options.eco_q));
    sum.eco_q = range.summary;
    sum.seconds["eco_q"] = clock.Lap();
    CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.35, ""}));
    // tr-proj projects one vector (the trace functional): the complement's
    // reflectors are applied to it instead of forming its basis.
    EcoRProjectorOptions projector_options = options.projector;
    if (options.selection.criterion == Criterion::kTraceProjection) {
      projector_options.form_complement_basis = false;
    }
    CRIRL_ASSIGN_OR_RETURN(projector,
                           EcoRProjector::Create(op, range.range, projector_options, progress));
    sum.projector = projector->summary();
    sum.eco_r.mode = options.eco_r.mode;
    sum.eco_r.input_dimension = range.summary.dimension;
    sum.eco_r.dimension = projector->dimension();
    sum.eco_r.relative_tolerance = options.projector.complement_tolerance;
    sum.eco_r.seconds = projector->summary().seconds;
  }
  sum.eco_r.pairs_without_transitions = rows_without_transitions;
  sum.seconds["eco_r"] = clock.Lap();

  // Step 6: Hessian terms.
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"hessian", 0.5, ""}));
  // tr-proj needs only the trace functional and the diagnostics' one Hessian,
  // both from the structured form, and tr-heu's Lanczos runs only
  // matrix-free products of it (HessianEstimator::Products); the SDP
  // criteria and tr-heu's dense reference form many Hessians and use the
  // stored M_e when they fit.
  const SelectionOptions& sel_options = options.selection;
  const bool forms_many_hessians =
      sel_options.criterion == Criterion::kTraceOpt ||
      sel_options.criterion == Criterion::kMaxEigenvalueOpt ||
      (sel_options.criterion == Criterion::kTraceHeuristic &&
       sel_options.eigen_solver == ExtremeEigenvalueSolver::kDense);
  const int64_t cache_doubles = forms_many_hessians ? options.max_cached_hessian_doubles : 0;
  CRIRL_ASSIGN_OR_RETURN(HessianEstimator hessians,
                         HessianEstimator::Create(policy, pairs, dataset, scores, cache_doubles,
                                                  SubProgress(progress, 0.5, 0.7)));
  sum.hessian_episodes = hessians.num_episodes();
  sum.hessian_cached = hessians.cached();
  sum.seconds["hessian"] = clock.Lap();

  // Steps 7-8: selection.
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"select", 0.7, ""}));
  CRIRL_ASSIGN_OR_RETURN(
      SelectionResult sel,
      dense ? SelectReward(eco_r->psi, hessians, options.selection, SubProgress(progress, 0.7, 0.9))
            : SelectRewardReduced(*projector, hessians, options.selection,
                                  SubProgress(progress, 0.7, 0.9)));
  result.reward = std::move(sel.reward);
  sum.selection = std::move(sel.summary);
  sum.seconds["select"] = clock.Lap();

  if (shortcuts.reward_only) {
    PairIds(pairs, &result.pair_state, &result.pair_action);
    sum.seconds["total"] = clock.Total();
    return result;
  }

  // Diagnostics of the final reward.
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"diagnostics", 0.9, ""}));
  SummarizeRewardDiagnostics(hessians, scores.scores, delta, result.reward, &sum);
  sum.seconds["diagnostics"] = clock.Lap();

  // Step 9: completion.
  CRIRL_RETURN_IF_ERROR(
      CompleteResult(pairs, dataset, options.completion, &result, &sum.completion));
  sum.seconds["completion"] = clock.Lap();
  sum.seconds["total"] = clock.Total();
  return result;
}

// The bootstrap of a finite solve: replicate b solves the episodes
// ResampleEpisodes(seed, b, N) with the same options and the full data's
// state and action counts (so one-hot features, theta's size and the
// completion table keep the full data's shape), and its reward over its own
// D_b (a subset of D: every pair of a resampled episode is in D) is read at
// D's pairs.
absl::StatusOr<BootstrapIntervals> FiniteBootstrap(const FiniteDataset& dataset,
                                                   const Matrix* state_features,
                                                   const CrIrlOptions& options,
                                                   const CrIrlResult& full,
                                                   const ProgressCallback& progress, double lo) {
  CrIrlOptions replicate_options = options;
  replicate_options.bootstrap = BootstrapOptions{};
  // Behavioural cloning maximises the same objective on every replicate;
  // starting it at the full data's theta, which is close, saves most of its
  // Newton iterations (docs/benchmarks.md "Bootstrap intervals").
  if (!options.theta.has_value()) replicate_options.bc.initial_theta = full.theta;
  const int32_t num_states = dataset.EffectiveNumStates();
  const int32_t num_actions = dataset.EffectiveNumActions();
  const int32_t num_episodes = static_cast<int32_t>(dataset.episodes.size());
  // Replicates of a short solve run without the inner callback
  // (PollReplicatesInside; on Taxi-100 the abandonable calls' threads and
  // copies cost 14 % of the replicates on 2 threads).
  const bool poll_inside = PollReplicatesInside(full.summary.seconds);
  auto solve = [&](int32_t, const std::vector<int32_t>& episodes,
                   const ProgressCallback& polled) -> absl::StatusOr<Vector> {
    const ProgressCallback inner = poll_inside ? polled : ProgressCallback();
    FiniteDataset replicate;
    replicate.num_states = num_states;
    replicate.num_actions = num_actions;
    replicate.gamma = dataset.gamma;
    replicate.episodes.reserve(episodes.size());
    for (int32_t e : episodes) replicate.episodes.push_back(dataset.episodes[e]);
    CRIRL_ASSIGN_OR_RETURN(CrIrlResult r,
                           SolveFiniteOnce(replicate, state_features, replicate_options, inner,
                                           ReplicateShortcuts{.qr_score_range = true,
                                                              .reward_only = true}));
    Vector on_full = Vector::Constant(full.reward.size(), std::numeric_limits<double>::quiet_NaN());
    // Both pair lists are sorted by (state, action); D_b is a subset of D.
    size_t j = 0;
    for (size_t i = 0; i < r.pair_state.size(); ++i) {
      while (j < full.pair_state.size() &&
             std::pair(full.pair_state[j], full.pair_action[j]) <
                 std::pair(r.pair_state[i], r.pair_action[i])) {
        ++j;
      }
      if (j == full.pair_state.size() || full.pair_state[j] != r.pair_state[i] ||
          full.pair_action[j] != r.pair_action[i]) {
        return absl::InternalError("bootstrap: a replicate visited a pair outside D");
      }
      on_full(static_cast<Eigen::Index>(j)) = r.reward(static_cast<Eigen::Index>(i));
    }
    return on_full;
  };
  return RunBootstrap(options.bootstrap, num_episodes, full.reward, solve, progress, lo, 1.0);
}

}  // namespace

absl::StatusOr<CrIrlResult> SolveFinite(const FiniteDataset& dataset,
                                        const Matrix* state_features,
                                        const CrIrlOptions& options,
                                        const ProgressCallback& progress) {
  const int32_t replicates = options.bootstrap.replicates;
  // The full-data solve takes 1 / (1 + replicates) of the reported progress.
  const double full_share = 1.0 / (1.0 + std::max(0, replicates));
  CRIRL_ASSIGN_OR_RETURN(
      CrIrlResult result,
      SolveFiniteOnce(dataset, state_features, options,
                      replicates > 0 ? SubProgress(progress, 0.0, full_share) : progress));
  if (replicates > 0) {
    Stopwatch clock;
    CRIRL_ASSIGN_OR_RETURN(result.bootstrap, FiniteBootstrap(dataset, state_features, options,
                                                             result, progress, full_share));
    result.summary.seconds["bootstrap"] = clock.Lap();
    result.summary.seconds["total"] += result.summary.seconds["bootstrap"];
  }
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"done", 1.0, ""}));
  return result;
}

}  // namespace crirl
