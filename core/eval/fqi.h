// Fitted Q-iteration (thesis 2.4.1, Alg. 2.5; Ernst, Geurts and Wehenkel
// 2005) with extremely randomized trees (core/eval/extra_trees.h) as the
// regressor, over a batch of transitions with a scalar action and a finite
// set of candidate actions for the max.
//
// Q_0 = 0 and, for n = 1..N, Q_n is the forest fitted on the inputs
// (s_i, a_i) with targets
//
//   y_i = r_i                                     if s'_i is terminal,
//   y_i = r_i + gamma max_{a in A} Q_{n-1}(s'_i, a)   otherwise.
//
// (Alg. 2.5 prints "arg max" in the target; the value, max, is meant.)
// Terminal successors are absorbing with value 0, so they do not bootstrap.
#ifndef CRIRL_CORE_EVAL_FQI_H_
#define CRIRL_CORE_EVAL_FQI_H_

#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/base/types.h"
#include "core/eval/extra_trees.h"

namespace crirl {

// A batch of transitions (s_i, a_i, r_i, s'_i, done_i), one per row.
struct FqiTransitions {
  Matrix states;              // num_samples x state_dim
  Vector actions;             // num_samples; any finite value (need not be in A)
  Vector rewards;             // num_samples
  Matrix next_states;         // num_samples x state_dim
  std::vector<bool> terminal;  // num_samples; true = s'_i is absorbing

  int64_t num_samples() const { return states.rows(); }
  // Shapes consistent, at least one sample, all values finite.
  // InvalidArgument naming the field otherwise.
  absl::Status Validate() const;
};

struct FqiOptions {
  int32_t iterations = 20;  // N (thesis 5.4)
  double gamma = 0.95;      // thesis 5.4, Car on the Hill; in [0, 1]
  // The regressor of every iteration; trees.seed is ignored: the forest of
  // iteration n is seeded with the n-th draw of std::mt19937_64(seed).
  ExtraTreesOptions trees;
  uint64_t seed = 1;
  absl::Status Validate() const;
};

// What happened at iteration n.
struct FqiIterationSummary {
  int32_t iteration = 0;  // n, from 1
  double mean_target = 0.0;
  // max_i |Q_n(s_i, a_i) - Q_{n-1}(s_i, a_i)| over the training pairs: the
  // sup-norm change of the fitted values (Q_0 = 0).
  double max_change = 0.0;
  ExtraTreesSummary trees;
};

struct FqiResult {
  ExtraTreesRegressor q;  // Q_N, inputs (s, a)
  std::vector<FqiIterationSummary> iterations;
};

// Called after Q_n is fitted (n = 1..N) with the forest (valid only during
// the call). A non-OK status stops FQI, which returns that status.
using FqiIterationCallback =
    std::function<absl::Status(int32_t iteration, const ExtraTreesRegressor& q)>;

// Runs N iterations of FQI (see the file comment) over `transitions`, with
// the max taken over `action_set` (non-empty, finite). InvalidArgument on
// bad options, transitions or action set; the callback's status if it
// fails. Deterministic given options.seed.
absl::StatusOr<FqiResult> FittedQIteration(const FqiTransitions& transitions,
                                           ConstVectorRef action_set,
                                           const FqiOptions& options = {},
                                           const FqiIterationCallback& callback = {});

// The greedy policy of a Q forest with inputs (s, a): argmax_{a in A} Q(s, a),
// ties to the first action of A. Borrows the forest, which must outlive it.
class GreedyPolicy {
 public:
  // InvalidArgument if q is null, q->num_inputs() != state_dim + 1 or the
  // action set is empty or not finite.
  static absl::StatusOr<GreedyPolicy> Create(const ExtraTreesRegressor* q,
                                             int32_t state_dim,
                                             ConstVectorRef action_set);

  // Q(s, a) for every row s of `states` (state_dim columns) and a in A:
  // num_states x |A|.
  Matrix QValues(ConstMatrixRef states) const;
  // The greedy action for every row of `states`.
  Vector Actions(ConstMatrixRef states) const;
  // The greedy action at one state (state.size() == state_dim).
  double Action(absl::Span<const double> state) const;

  const Vector& action_set() const { return action_set_; }

 private:
  GreedyPolicy(const ExtraTreesRegressor* q, int32_t state_dim, Vector action_set)
      : q_(q), state_dim_(state_dim), action_set_(std::move(action_set)) {}

  const ExtraTreesRegressor* q_;
  int32_t state_dim_;
  Vector action_set_;
};

}  // namespace crirl

#endif  // CRIRL_CORE_EVAL_FQI_H_
