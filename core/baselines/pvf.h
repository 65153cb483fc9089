// Proto-Value Functions (thesis 2.4.2, Mahadevan and Maggioni 2007) as reward
// features for the CR-IRL selection step (thesis 5.2.1, Fig. 5.7).
//
// The graph: nodes are the visited states, W(s, s') = 1 (or the count) when
// the data holds a transition s -> s' between consecutive steps (2.24),
// symmetrised W <- (W + W^T) / 2. The PVFs are the eigenvectors of the
// smallest eigenvalues of the normalised Laplacian D^{-1/2} (D - W) D^{-1/2}
// (2.26), or of the combinatorial one D - W. An isolated state (degree 0)
// gets a zero row and column in the normalised Laplacian (Chung's
// convention), so its indicator is a 0-eigenvector.
//
// Extension to the visited pairs D (state features, state-action rewards):
//   kPerAction (default): psi_{i,b}(s, a) = phi_i(s) [a = b], F = k |A|
//     features, so the reward can prefer actions (what CR-IRL's rewards over
//     D need);
//   kShared: psi_i(s, a) = phi_i(s) on every visited (s, a), F = k.
// The result is orthonormalised over D by Gram-Schmidt in PVF order (smallest
// eigenvalue first), dropping columns that become dependent.
#ifndef CRIRL_CORE_BASELINES_PVF_H_
#define CRIRL_CORE_BASELINES_PVF_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/finite/trajectory.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/behavioral_cloning.h"
#include "core/steps/eco_q.h"
#include "core/steps/reward_completion.h"
#include "core/steps/reward_selection.h"

namespace crirl {

enum class LaplacianType { kNormalized, kCombinatorial };
enum class PvfExtension { kPerAction, kShared };

struct PvfOptions {
  // Eigenvectors kept (the thesis's Taxi experiment uses 100); at most the
  // number of visited states.
  int32_t num_features = 20;
  LaplacianType laplacian = LaplacianType::kNormalized;
  bool weighted = false;  // W(s, s') = transition count instead of 1
  PvfExtension extension = PvfExtension::kPerAction;
  // Gram-Schmidt drops a column whose residual norm is below
  // relative_tolerance times its norm before orthogonalisation.
  double relative_tolerance = 1e-8;
  absl::Status Validate() const;
};

struct StatePvf {
  std::vector<int32_t> states;  // visited states, increasing (graph nodes)
  Matrix vectors;               // |states| x k, orthonormal columns
  Vector eigenvalues;           // k, increasing
  int64_t num_edges = 0;        // undirected edges incl. self-loops
  int32_t num_components = 0;   // connected components of the graph
  int32_t isolated_states = 0;  // degree 0
};

// The graph and its k smallest eigenpairs. InvalidArgument for an invalid
// dataset or options.
absl::StatusOr<StatePvf> ComputeStatePvf(const FiniteDataset& dataset, const PvfOptions& options);

// Orthonormal features over D (|D| x F', F' <= F) from state PVFs, extended
// as options.extension says. `pvf.states` must contain every state of D.
absl::StatusOr<Matrix> PvfPairFeatures(const VisitedPairs& pairs, const StatePvf& pvf,
                                       int32_t num_actions, const PvfOptions& options);

// In-order Gram-Schmidt (twice, for stability) of the columns of `m`;
// a column whose residual falls below relative_tolerance * max(its norm,
// reference_norm) is dropped (reference_norm: the scale of the columns before
// some operator shrank them).
Matrix OrthonormalizeColumns(ConstMatrixRef m, double relative_tolerance,
                             double reference_norm = 0.0);

// How SolvePvf makes the PVF features stationary points of the policy
// gradient (thesis 5.2.1). P = Phi Phi^T is the projection onto the ECO-Q
// space null(G^T D) = range(D G)^perp (4.3.2, computed with eco_q).
enum class PvfStationarity {
  kNone,  // raw PVFs (diagnostics only)
  // psi = P pvf: the literal reading. It makes psi stationary as a
  // Q-function (G^T D psi = 0), not as a reward: the REINFORCE gradient of
  // the selected reward stays large (measured: 0.072 vs 0.022 for kShapedEcoQ
  // on the gridworld test, 4.5 vs 0.6 on Taxi with 100 PVFs).
  kProjectScores,
  // psi = (I - pi_tilde) P pvf (the default): the projected PVFs are used as
  // Q-features and turned into rewards by the model-free shaping operator of
  // ECO-R (4.14), so the rewards themselves satisfy the first-order
  // condition, as ECO-R do. PVFs thus replace the ECO-Q basis Phi.
  kShapedEcoQ,
};
std::string_view PvfStationarityName(PvfStationarity s);  // "none", "project", "shaped"

struct PvfSolveOptions {
  // Expert policy model and fit, as in CrIrlOptions.
  double eps = 0.0;
  std::optional<Vector> theta;
  BcOptions bc;
  OccupancyEstimator occupancy = OccupancyEstimator::kStateTimesPolicy;
  PvfOptions pvf;
  // Thesis 5.2.1: the Hessian criterion needs features at which the policy
  // gradient vanishes, so the PVFs "remove the projections on the space
  // spanned by the gradient log-policy" before the selection.
  PvfStationarity stationarity = PvfStationarity::kShapedEcoQ;
  EcoQOptions eco_q;
  // tr-heu with definiteness ratio 0.5: at the selection's default 0.1 the
  // filter keeps none of the PVF features in any stationarity mode (measured
  // on the gridworld and Taxi tests, as for ECO-R in tests/core/crirl_test.cc).
  SelectionOptions selection = [] {
    SelectionOptions s;
    s.criterion = Criterion::kTraceHeuristic;
    s.definiteness_ratio = 0.5;
    return s;
  }();
  CompletionOptions completion;
  int64_t max_cached_hessian_doubles = int64_t{1} << 27;
  absl::Status Validate() const;
};

struct PvfSolveSummary {
  int32_t num_episodes = 0;
  int32_t num_pairs = 0;   // |D|
  int32_t num_states = 0;
  int32_t num_actions = 0;
  int32_t num_params = 0;
  std::optional<BcSummary> bc;
  // Graph.
  int32_t graph_states = 0;
  int64_t graph_edges = 0;
  int32_t graph_components = 0;
  Vector pvf_eigenvalues;      // the k kept, increasing
  int32_t pvf_dimension = 0;   // orthonormal features over D before projection
  PvfStationarity stationarity = PvfStationarity::kShapedEcoQ;
  std::optional<EcoQSummary> eco_q;  // unless kNone
  int32_t projected_dimension = 0;   // features after the stationarity step
  // ||REINFORCE gradient estimate|| (2.36) of the selected reward.
  double gradient_estimate_norm = 0.0;
  SelectionSummary selection;
  std::optional<CompletionSummary> completion;
  // bc, occupancy, pvf, projection, hessian, select, completion, total.
  std::map<std::string, double> seconds;
};

struct PvfSolveResult {
  Vector theta;
  std::vector<int32_t> pair_state;   // D, sorted by (state, action)
  std::vector<int32_t> pair_action;
  Matrix features;                   // |D| x projected_dimension, orthonormal
  Vector reward;                     // over D, unit norm
  std::optional<Matrix> table;       // |S| x |A| when both sizes are known
  PvfSolveSummary summary;
};

// CR-IRL's selection step (Alg. 4.1 steps 6-9, tr-heu by default) with PVF
// features instead of ECO-R: BC (unless theta is given), D, occupancy,
// scores, PVFs over D, projection, Hessian terms, SelectReward,
// CompleteReward. `state_features` as in SolveFinite. Errors as SolveFinite's;
// FailedPrecondition when the projection leaves no feature.
absl::StatusOr<PvfSolveResult> SolvePvf(const FiniteDataset& dataset,
                                        const Matrix* state_features,
                                        const PvfSolveOptions& options,
                                        const ProgressCallback& progress = {});

}  // namespace crirl

#endif  // CRIRL_CORE_BASELINES_PVF_H_
