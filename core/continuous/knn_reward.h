// The kNN-extended continuous reward: the reward recovered by CR-IRL on the
// visited state-action pairs D (the "support") extended to all of S x A by
// kernel k-nearest-neighbour regression (thesis 4.3.3), optionally with the
// soft penalisation of 5.3.3. This is the model a server stores, ships and
// evaluates; it is a value type (cheap to copy: the kd-trees are shared,
// built once at the first evaluation, Prepare) whose fields are exposed so a JSON/protobuf layer can write
// them and rebuild the model with Create().
//
// Kernel (4.3.3), on the joint space:
//   K((s,a),(s',a')) = exp(-||s - s'||^2 / (2 sigma_S^2) - ||a - a'||^2 / (2 sigma_A^2))
// Extended reward, with N_k(s,a) the k nearest support pairs:
//   Rhat(s,a) = sum_{i in N_k} K_i r_i / sum_{i in N_k} K_i
// (computed with the nearest kernel value factored out, so a query far from
// all support points still gets the kernel-weighted mean of its k nearest
// values instead of 0/0).
//
// Nearest-neighbour metric (DEVIATION). The thesis takes the k nearest
// pairs under the Euclidean distance on the raw (s, a). We search in the
// scaled space x = (s / sigma_S, a / sigma_A), where 1/2 ||x - x'||^2 is
// exactly the kernel exponent, so the "nearest" pairs are the ones with the
// largest kernel weights. The two coincide when sigma_S = sigma_A (the
// thesis's setting, 4 and 4); otherwise the thesis's choice could pick a
// neighbour with a smaller weight than one it skips.
//
// Soft penalisation (5.3.3), when options.penalty.enabled:
//   R(s,a) = alpha Rbar(s,a) + (1 - alpha) pbar(s,a)
//   Rbar   = (Rhat - r_min) / (r_max - r_min)   (r_min, r_max over the
//            support values; Rhat is a convex combination of them, so Rbar
//            lies in [0, 1]; Rbar = 0 when all support values are equal)
//   pbar   = min(1, P(s,a) / P_max),  P(s,a) = sum over the k_p nearest
//            support pairs of the unnormalised kernel with sigma_S = sigma_A =
//            sigma_p (nearest in the space (s, a) / sigma_p),
//            P_max = max over support pairs (s'', a'') of P(s'', a'')
//            (computed once, by Prepare; each support pair counts itself, so
//            P_max >= 1).
// Choices (documented deviations):
//   * The thesis applies the penalised formula only to pairs not in D. We
//     apply it (and the kNN formula) everywhere: R is then continuous, and a
//     query equal to a support pair, a measure-zero event in continuous
//     spaces, would otherwise need exact floating-point matching. At a
//     support pair pbar is close to 1 where the data is dense.
//   * pbar is clamped at 1: between close support pairs P can exceed P_max
//     (e.g. the midpoint of two pairs at distance d << sigma_p), and the
//     clamp keeps the thesis's claim that R lies in [0, 1].
//   * Defaults are the thesis's (k = 2, sigma_S = sigma_A = 4, k_p = 5,
//     sigma_p = 4, alpha = 0.5); the penalty is disabled by default so that
//     Evaluate returns the plain 4.3.3 extension in reward units unless the
//     caller opts into the [0, 1]-scaled penalised reward.
//   * k (k_p) larger than the number of support pairs n uses all n pairs.
//
// Ties at the k-th neighbour are broken arbitrarily by the kd-tree and by
// lowest index by the brute-force reference; with continuous data they have
// probability zero.
#ifndef CRIRL_CORE_CONTINUOUS_KNN_REWARD_H_
#define CRIRL_CORE_CONTINUOUS_KNN_REWARD_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <span>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"

namespace crirl {

// The kNN defaults (k and k_p below), named so that callers estimating a
// job's memory (server/jobs/job_memory.cc) read the same numbers.
inline constexpr int32_t kDefaultKnnNeighbors = 2;
inline constexpr int32_t kDefaultKnnPenaltyNeighbors = 5;

struct KnnPenaltyOptions {
  bool enabled = false;
  double alpha = 0.5;         // weight of Rbar, in [0, 1]
  double bandwidth = 4.0;     // sigma_p > 0
  int32_t num_neighbors = kDefaultKnnPenaltyNeighbors;  // k_p >= 1
};

struct KnnRewardOptions {
  int32_t num_neighbors = kDefaultKnnNeighbors;  // k >= 1
  double state_bandwidth = 4.0;   // sigma_S > 0
  double action_bandwidth = 4.0;  // sigma_A > 0
  KnnPenaltyOptions penalty;
  // InvalidArgument naming the field ("num_neighbors", "state_bandwidth",
  // "action_bandwidth", "penalty.alpha", "penalty.bandwidth",
  // "penalty.num_neighbors"). The penalty fields are checked even when the
  // penalty is disabled.
  absl::Status Validate() const;
};

// How a transition ends, for the terminal rewards below (issue 23).
enum class TransitionEnd : uint8_t {
  kContinues = 0,      // the next state is not terminal
  kAbsorbing = 1,      // enters the absorbing state the data's terminated
                       // episodes entered (done = 1; Car: the goal)
  kOtherTerminal = 2,  // enters a terminal state outside the data (Car:
                       // off the left edge or too fast)
};

// The rewards of transitions by how they end: the absorbing state of
// episodic data (thesis 2.1: "a state s from which no other states can be
// reached") made part of the continuous reward. A learner that stops an
// episode at a terminal state (FQI with terminal flags) cannot see the
// absorbing state's own reward stream, so its discounted value is folded
// into the reward of the transition that enters it (core/absorbing_reward.h
// derives these numbers; docs/algorithm.md "Absorbing state"):
//   continuing     R(s,a) + continuing_offset
//   absorbing      absorbing_constant                (absorbing_replaces_pair_reward)
//                  R(s,a) + continuing_offset + absorbing_constant   (otherwise)
//   other terminal R(s,a) + continuing_offset + other_terminal_constant
//                  (unset: as a continuing transition)
struct KnnTerminalRewards {
  double continuing_offset = 0.0;
  double absorbing_constant = 0.0;
  bool absorbing_replaces_pair_reward = false;
  std::optional<double> other_terminal_constant;
  // InvalidArgument naming "terminal.<field>" for a non-finite value.
  absl::Status Validate() const;
};

class KnnRewardModel {
 public:
  // support_states n x ds, support_actions n x da, rewards size n (n >= 1,
  // ds, da >= 1, all finite, n < 2^31). Scales the support; the kd-trees
  // and, with the penalty, P_max are built by Prepare at the first
  // evaluation (once, thread-safe; copies share them): a solve's own model
  // is usually written out, not evaluated, and every reader rebuilds them.
  // InvalidArgument naming the field: "support_states", "support_actions",
  // "rewards", or an options field. `progress` (phase "extension") is
  // polled; CancelledError when it asks to stop.
  static absl::StatusOr<KnnRewardModel> Create(Matrix support_states, Matrix support_actions,
                                               Vector rewards,
                                               const KnnRewardOptions& options = {},
                                               const ProgressCallback& progress = {});

  // The fields Create() takes (for serialisation).
  const Matrix& support_states() const { return states_; }
  const Matrix& support_actions() const { return actions_; }
  const Vector& rewards() const { return rewards_; }
  const KnnRewardOptions& options() const { return options_; }

  int64_t num_support() const { return states_.rows(); }
  int32_t state_dim() const { return static_cast<int32_t>(states_.cols()); }
  int32_t action_dim() const { return static_cast<int32_t>(actions_.cols()); }
  double reward_min() const { return reward_min_; }
  double reward_max() const { return reward_max_; }
  // P_max of the header comment; 0 when the penalty is disabled. Derived:
  // computed (Prepare) at the first call or evaluation, it need not be
  // serialised.
  double penalty_normalizer() const;
  // Builds what evaluations need and Create leaves to the first one (once per
  // model, shared by its copies, thread-safe): the penalty's kd-tree and
  // P_max (n k_p-NN queries) and the reward tree when the penalty shares it
  // (otherwise the first reward-space search builds that one).
  // A solve that evaluates its own model calls it with its callback: polled
  // as Create is (phase "extension"); CancelledError when `progress` asks to
  // stop (nothing is kept). Evaluations call it without one.
  absl::Status Prepare(const ProgressCallback& progress = {}) const;
  // The model's range over all of S x A: [0, 1] with the penalty (the
  // clamped mix), [reward_min, reward_max] without (a kernel mean is a convex
  // combination of the support values).
  double value_lower_bound() const;
  double value_upper_bound() const;

  // The terminal rewards, unset for a model without them (every model
  // written before issue 23): then EvaluateTransitions equals Evaluate.
  const std::optional<KnnTerminalRewards>& terminal() const { return terminal_; }
  // A copy of this model with `terminal` (shares the index). InvalidArgument
  // from KnnTerminalRewards::Validate.
  absl::StatusOr<KnnRewardModel> WithTerminal(std::optional<KnnTerminalRewards> terminal) const;
  // A copy of this model with other support values (same support points,
  // options and terminal rewards; shares the index), keeping this model's
  // reward_min / reward_max so that the penalised form normalises both
  // alike (the bootstrap's interval ends, continuous_crirl.h
  // EvaluateRewardInterval). InvalidArgument ("rewards") for a wrong size
  // or a non-finite value.
  absl::StatusOr<KnnRewardModel> WithSupportValues(Vector rewards) const;

  // R at m query pairs: states m x ds, actions m x da (row j = pair j).
  // Uses the kd-tree: O(m (log n + k)) with no per-query allocation for joint
  // dimensions ds + da <= 8. InvalidArgument ("states"/"actions") for wrong
  // shapes or non-finite values; m = 0 gives an empty vector.
  absl::StatusOr<Vector> Evaluate(ConstMatrixRef states, ConstMatrixRef actions) const;
  // Evaluate at the support pairs themselves, i.e. Evaluate(support_states(),
  // support_actions()), bit for bit, reusing the penalty density at each
  // support pair that Prepare computed for P_max (one search per pair instead
  // of two when the penalty has its own tree).
  Vector EvaluateSupport() const;
  // The same by exhaustive O(m n) search: the reference for tests. Agrees
  // with Evaluate to round-off (bitwise, except for ties).
  absl::StatusOr<Vector> EvaluateBruteForce(ConstMatrixRef states, ConstMatrixRef actions) const;
  // The reward of m transitions (s_j, a_j) -> s'_j that end as ends[j]
  // (KnnTerminalRewards above; without terminal() every end gives R(s,a)).
  // InvalidArgument as Evaluate, or "ends" when ends.size() != m.
  absl::StatusOr<Vector> EvaluateTransitions(ConstMatrixRef states, ConstMatrixRef actions,
                                             std::span<const TransitionEnd> ends) const;

  struct Index;  // kd-trees and scaled support points (defined in the .cc)

 private:
  KnnRewardModel() = default;
  absl::Status CheckQuery(ConstMatrixRef states, ConstMatrixRef actions) const;

  Matrix states_;
  Matrix actions_;
  Vector rewards_;
  KnnRewardOptions options_;
  double reward_min_ = 0.0;
  double reward_max_ = 0.0;
  std::optional<KnnTerminalRewards> terminal_;
  std::shared_ptr<const Index> index_;
};

}  // namespace crirl

#endif  // CRIRL_CORE_CONTINUOUS_KNN_REWARD_H_
