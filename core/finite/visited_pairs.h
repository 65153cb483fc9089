// The set D of visited state-action pairs and the per-pair statistics every
// CR-IRL step needs: occupancy weights (4.8 / 4.9) and the per-trajectory
// discounted visit matrix Gamma.
#ifndef CRIRL_CORE_FINITE_VISITED_PAIRS_H_
#define CRIRL_CORE_FINITE_VISITED_PAIRS_H_

#include <cstdint>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/trajectory.h"

namespace crirl {

// How delta(s, a), the discounted state-action occupancy over D, is estimated.
enum class OccupancyEstimator {
  // (4.9): d_hat(s) pi_theta(a|s) with the discounted state-visit estimate;
  // Alg. 4.1 step 1. Uses the known policy, so only d(s) is estimated (lower
  // variance, B.2). The default.
  kStateTimesPolicy,
  // (4.8): the discounted state-action visit frequency.
  kMonteCarlo,
};
std::string_view OccupancyEstimatorName(OccupancyEstimator e);
absl::StatusOr<OccupancyEstimator> ParseOccupancyEstimator(std::string_view name);

class VisitedPairs {
 public:
  // Collects D from a validated dataset (pairs sorted by (state, action)).
  static VisitedPairs FromDataset(const FiniteDataset& dataset);

  int32_t size() const { return static_cast<int32_t>(state_.size()); }
  int32_t state(int32_t j) const { return state_[j]; }
  int32_t action(int32_t j) const { return action_[j]; }
  // Index of (s, a) in D, or -1.
  int32_t Find(int32_t s, int32_t a) const;
  // Pair indices of state s (consecutive, as pairs are sorted), or empty.
  const std::vector<int32_t>& PairsOfState(int32_t s) const;
  // Visited states in increasing order.
  const std::vector<int32_t>& states() const { return states_; }
  int64_t visits(int32_t j) const { return visits_[j]; }

  // Gamma (|D| x N): Gamma[j, e] = sum of gamma^t over the visits of pair j in
  // episode e, so the discounted return of e under psi is Gamma[:, e]^T psi
  // (4.15).
  const SparseMatrix& discounted_visits() const { return gamma_visits_; }

 private:
  std::vector<int32_t> state_, action_;
  std::vector<int64_t> visits_;
  std::vector<int32_t> states_;
  std::unordered_map<int64_t, int32_t> index_;
  std::unordered_map<int32_t, std::vector<int32_t>> by_state_;
  SparseMatrix gamma_visits_;
  int64_t num_actions_ = 0;
};

// delta over D (size |D|) for the given estimator. For kStateTimesPolicy,
// `pi` is the policy table (num_states x num_actions) of pi_theta.
Vector EstimateOccupancy(const VisitedPairs& pairs, const FiniteDataset& dataset,
                         OccupancyEstimator estimator, ConstMatrixRef pi);

}  // namespace crirl

#endif  // CRIRL_CORE_FINITE_VISITED_PAIRS_H_
