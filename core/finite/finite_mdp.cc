#include "core/finite/finite_mdp.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <string>

#include <Eigen/SparseCore>
#include <Eigen/SparseLU>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"

namespace crirl {
namespace {

// Tolerance on "sums to 1" for transition rows, mu and policy rows. Loose
// enough for distributions computed in floating point (softmax, normalised
// counts), tight enough to catch a genuinely wrong row.
constexpr double kSumTolerance = 1e-9;

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor>;
using Triplet = Eigen::Triplet<double>;

bool IsAbsorbing(const FiniteMdp& mdp, int32_t s) {
  return mdp.absorbing_state >= 0 && s == mdp.absorbing_state;
}

const std::vector<std::pair<int32_t, double>>& Row(const FiniteMdp& mdp,
                                                   int32_t s, int32_t a) {
  return mdp.transitions[static_cast<size_t>(s) * mdp.num_actions + a];
}

// Checks that `m` is a finite num_states x num_actions matrix; `name` is the
// argument's name in error messages.
absl::Status ValidateStateActionMatrix(const FiniteMdp& mdp, ConstMatrixRef m,
                                       const char* name) {
  if (m.rows() != mdp.num_states || m.cols() != mdp.num_actions) {
    return absl::InvalidArgumentError(absl::StrCat(
        name, ": has shape ", m.rows(), "x", m.cols(), ", expected num_states x ",
        "num_actions = ", mdp.num_states, "x", mdp.num_actions));
  }
  return CheckFiniteEntries(m, name);
}

// A stochastic policy: the right shape, entries in [0, 1], rows summing to 1.
absl::Status ValidatePolicy(const FiniteMdp& mdp, ConstMatrixRef policy) {
  CRIRL_RETURN_IF_ERROR(ValidateStateActionMatrix(mdp, policy, "policy"));
  for (Eigen::Index s = 0; s < policy.rows(); ++s) {
    double sum = 0.0;
    for (Eigen::Index a = 0; a < policy.cols(); ++a) {
      const double p = policy(s, a);
      if (p < 0.0 || p > 1.0) {
        return absl::InvalidArgumentError(absl::StrCat(
            "policy(", s, ", ", a, "): ", p, " is outside [0, 1]"));
      }
      sum += p;
    }
    if (std::abs(sum - 1.0) > kSumTolerance) {
      return absl::InvalidArgumentError(absl::StrCat(
          "policy row ", s, ": probabilities sum to ", sum, ", not 1"));
    }
  }
  return absl::OkStatus();
}

// P_pi as a sparse num_states x num_states matrix, P_pi(s, s') =
// sum_a pi(a|s) P(s'|s, a), with the absorbing state's row and column left
// empty: V(absorbing) = 0 and the absorbing state is never "visited" (the
// episode has ended), so neither equation needs them.
SparseMatrix PolicyTransitionMatrix(const FiniteMdp& mdp,
                                    ConstMatrixRef policy) {
  std::vector<Triplet> triplets;
  triplets.reserve(mdp.transitions.size() * 2);
  for (int32_t s = 0; s < mdp.num_states; ++s) {
    if (IsAbsorbing(mdp, s)) continue;
    for (int32_t a = 0; a < mdp.num_actions; ++a) {
      const double pi = policy(s, a);
      if (pi == 0.0) continue;
      for (const auto& [next, p] : Row(mdp, s, a)) {
        if (p == 0.0 || IsAbsorbing(mdp, next)) continue;
        triplets.emplace_back(s, next, pi * p);  // duplicates are summed
      }
    }
  }
  SparseMatrix p_pi(mdp.num_states, mdp.num_states);
  p_pi.setFromTriplets(triplets.begin(), triplets.end());
  return p_pi;
}

// Solves (I - gamma M) x = b by sparse LU, where M is P_pi or its transpose
// (empty absorbing row/column, so that row of the system reads x = b).
// FailedPrecondition when the system is singular, which for gamma < 1 cannot
// happen (I - gamma P_pi is strictly diagonally dominant) and for gamma = 1
// means the policy has a closed loop that never reaches the absorbing state.
absl::StatusOr<Vector> SolveDiscountedSystem(const SparseMatrix& m,
                                             double gamma, const Vector& b,
                                             const char* what) {
  const Eigen::Index n = m.rows();
  SparseMatrix identity(n, n);
  identity.setIdentity();
  SparseMatrix a = identity - gamma * m;
  a.makeCompressed();

  Eigen::SparseLU<SparseMatrix, Eigen::COLAMDOrdering<int>> lu;
  lu.analyzePattern(a);
  lu.factorize(a);
  const std::string hint =
      gamma >= 1.0
          ? " (with gamma = 1 the policy must reach the absorbing state with "
            "probability 1 from every state)"
          : "";
  if (lu.info() != Eigen::Success) {
    return absl::FailedPreconditionError(absl::StrCat(
        what, ": the linear system is singular: ", lu.lastErrorMessage(),
        hint));
  }
  Vector x = lu.solve(b);
  if (lu.info() != Eigen::Success || !x.allFinite()) {
    return absl::FailedPreconditionError(
        absl::StrCat(what, ": the linear system is singular", hint));
  }
  // A nearly singular system can factorise with a tiny pivot; the residual
  // catches a meaningless solution.
  const double residual = (a * x - b).lpNorm<Eigen::Infinity>();
  const double scale = 1.0 + b.lpNorm<Eigen::Infinity>();
  if (!(residual <= 1e-8 * scale)) {
    return absl::FailedPreconditionError(absl::StrCat(
        what, ": the linear system is (nearly) singular, residual ", residual,
        hint));
  }
  return x;
}

// Q(s, a) = R(s, a) + gamma sum_s' P(s'|s, a) V(s'), zero at the absorbing
// state.
Matrix BellmanQ(const FiniteMdp& mdp, ConstMatrixRef reward, const Vector& v) {
  Matrix q(mdp.num_states, mdp.num_actions);
  for (int32_t s = 0; s < mdp.num_states; ++s) {
    for (int32_t a = 0; a < mdp.num_actions; ++a) {
      if (IsAbsorbing(mdp, s)) {
        q(s, a) = 0.0;
        continue;
      }
      double expected_next = 0.0;
      for (const auto& [next, p] : Row(mdp, s, a)) expected_next += p * v(next);
      q(s, a) = reward(s, a) + mdp.gamma * expected_next;
    }
  }
  return q;
}

// Portable uniform double in [0, 1) from the top 53 bits of one draw.
// mt19937_64's output sequence is fixed by the standard, but
// std::uniform_real_distribution / std::discrete_distribution are not (they
// differ between libstdc++ and libc++, and libstdc++'s can return 1.0), so we
// convert by hand: the same seed gives the same episodes on every platform.
double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// Inverse-CDF draw from weights[0..n) that sum to ~1: the first index whose
// cumulative weight exceeds u. Zero-weight entries are never chosen; if
// rounding leaves u beyond the last cumulative sum, the last positive entry
// is returned.
template <typename WeightAt>
int32_t SampleIndex(std::mt19937_64& rng, int32_t n, WeightAt weight_at) {
  const double u = Uniform01(rng);
  double cumulative = 0.0;
  int32_t last_positive = 0;
  for (int32_t i = 0; i < n; ++i) {
    const double w = weight_at(i);
    if (w <= 0.0) continue;
    cumulative += w;
    last_positive = i;
    if (u < cumulative) return i;
  }
  return last_positive;
}

}  // namespace

absl::Status FiniteMdp::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckPositive(num_states, "num_states"));
  CRIRL_RETURN_IF_ERROR(CheckPositive(num_actions, "num_actions"));
  // Written as `!(...)` so that NaN fails too.
  CRIRL_RETURN_IF_ERROR(CheckDiscount(gamma));
  const int64_t num_pairs = static_cast<int64_t>(num_states) * num_actions;
  if (static_cast<int64_t>(transitions.size()) != num_pairs) {
    return absl::InvalidArgumentError(absl::StrCat(
        "transitions: has ", transitions.size(),
        " entries, expected num_states * num_actions = ", num_pairs));
  }
  for (int64_t i = 0; i < num_pairs; ++i) {
    double sum = 0.0;
    for (size_t k = 0; k < transitions[i].size(); ++k) {
      const auto& [next, p] = transitions[i][k];
      if (next < 0 || next >= num_states) {
        return absl::InvalidArgumentError(
            absl::StrCat("transitions[", i, "][", k, "]: next state ", next,
                         " is out of range [0, ", num_states, ")"));
      }
      if (!(p >= 0.0 && p <= 1.0)) {
        return absl::InvalidArgumentError(
            absl::StrCat("transitions[", i, "][", k, "]: probability ", p,
                         " is outside [0, 1]"));
      }
      sum += p;
    }
    if (std::abs(sum - 1.0) > kSumTolerance) {
      return absl::InvalidArgumentError(absl::StrCat(
          "transitions[", i, "]: probabilities sum to ", sum, ", not 1"));
    }
  }
  if (reward.rows() != num_states || reward.cols() != num_actions) {
    return absl::InvalidArgumentError(absl::StrCat(
        "reward: has shape ", reward.rows(), "x", reward.cols(),
        ", expected num_states x num_actions = ", num_states, "x",
        num_actions));
  }
  CRIRL_RETURN_IF_ERROR(CheckFiniteEntries(reward, "reward"));
  if (initial.size() != num_states) {
    return absl::InvalidArgumentError(
        absl::StrCat("initial: has size ", initial.size(),
                     ", expected num_states = ", num_states));
  }
  double initial_sum = 0.0;
  for (int32_t s = 0; s < num_states; ++s) {
    if (!(initial(s) >= 0.0 && initial(s) <= 1.0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "initial[", s, "]: probability ", initial(s), " is outside [0, 1]"));
    }
    initial_sum += initial(s);
  }
  if (std::abs(initial_sum - 1.0) > kSumTolerance) {
    return absl::InvalidArgumentError(absl::StrCat(
        "initial: probabilities sum to ", initial_sum, ", not 1"));
  }
  if (absorbing_state < -1 || absorbing_state >= num_states) {
    return absl::InvalidArgumentError(
        absl::StrCat("absorbing_state: ", absorbing_state,
                     " is neither -1 nor in [0, ", num_states, ")"));
  }
  if (absorbing_state >= 0) {
    for (int32_t a = 0; a < num_actions; ++a) {
      const int64_t i = static_cast<int64_t>(absorbing_state) * num_actions + a;
      for (size_t k = 0; k < transitions[i].size(); ++k) {
        const auto& [next, p] = transitions[i][k];
        if (next != absorbing_state && p > 0.0) {
          return absl::InvalidArgumentError(absl::StrCat(
              "transitions[", i, "][", k, "]: the absorbing state ",
              absorbing_state, " moves to ", next, " with probability ", p,
              " under action ", a));
        }
      }
      if (reward(absorbing_state, a) != 0.0) {
        return absl::InvalidArgumentError(absl::StrCat(
            "reward(", absorbing_state, ", ", a, "): ",
            reward(absorbing_state, a),
            " is not zero at the absorbing state"));
      }
    }
  }
  return absl::OkStatus();
}

absl::Status ValueIterationOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckPositiveFinite(tolerance, "tolerance"));
  CRIRL_RETURN_IF_ERROR(CheckPositive(max_iterations, "max_iterations"));
  return absl::OkStatus();
}

absl::Status SamplingOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckPositive(num_episodes, "num_episodes"));
  CRIRL_RETURN_IF_ERROR(CheckPositive(horizon, "horizon"));
  return absl::OkStatus();
}

absl::StatusOr<ValueIterationResult> ValueIteration(
    const FiniteMdp& mdp, ConstMatrixRef reward,
    const ValueIterationOptions& options) {
  CRIRL_RETURN_IF_ERROR(mdp.Validate());
  CRIRL_RETURN_IF_ERROR(options.Validate());
  CRIRL_RETURN_IF_ERROR(ValidateStateActionMatrix(mdp, reward, "reward"));

  // Synchronous (Gauss-Jacobi) sweeps V_{k+1} = max_a [R + gamma P V_k].
  // For gamma < 1 this is a gamma-contraction in the sup norm; for gamma = 1
  // it converges only when every policy worth following terminates, hence
  // the FailedPrecondition below. The absorbing state's value is pinned to 0
  // (its reward in `reward`, if any, is ignored: the episode has ended).
  ValueIterationResult result;
  Vector v = Vector::Zero(mdp.num_states);
  for (int32_t k = 1; k <= options.max_iterations; ++k) {
    result.q = BellmanQ(mdp, reward, v);
    Vector next_v = result.q.rowwise().maxCoeff();
    if (!next_v.allFinite()) {
      return absl::FailedPreconditionError(absl::StrCat(
          "value iteration diverged (non-finite values) after ", k,
          " iterations"));
    }
    result.residual = (next_v - v).lpNorm<Eigen::Infinity>();
    result.iterations = k;
    v = std::move(next_v);
    if (result.residual < options.tolerance) {
      result.v = std::move(v);
      result.greedy.resize(mdp.num_states);
      for (int32_t s = 0; s < mdp.num_states; ++s) {
        // Strict '>' keeps the lowest index on ties.
        int32_t best = 0;
        for (int32_t a = 1; a < mdp.num_actions; ++a) {
          if (result.q(s, a) > result.q(s, best)) best = a;
        }
        result.greedy[s] = best;
      }
      return result;
    }
  }
  return absl::FailedPreconditionError(absl::StrCat(
      "value iteration did not converge within max_iterations = ",
      options.max_iterations, ": last residual ", result.residual,
      " >= tolerance ", options.tolerance,
      mdp.gamma >= 1.0 ? " (gamma = 1: some loop accumulates reward forever?)"
                       : ""));
}

absl::StatusOr<PolicyEvaluation> EvaluatePolicy(const FiniteMdp& mdp,
                                                ConstMatrixRef reward,
                                                ConstMatrixRef policy) {
  CRIRL_RETURN_IF_ERROR(mdp.Validate());
  CRIRL_RETURN_IF_ERROR(ValidateStateActionMatrix(mdp, reward, "reward"));
  CRIRL_RETURN_IF_ERROR(ValidatePolicy(mdp, policy));

  // r_pi(s) = sum_a pi(a|s) R(s, a), zero at the absorbing state.
  Vector r_pi = (policy.array() * reward.array()).rowwise().sum();
  if (mdp.absorbing_state >= 0) r_pi(mdp.absorbing_state) = 0.0;

  const SparseMatrix p_pi = PolicyTransitionMatrix(mdp, policy);
  PolicyEvaluation result;
  CRIRL_ASSIGN_OR_RETURN(
      result.v, SolveDiscountedSystem(p_pi, mdp.gamma, r_pi, "EvaluatePolicy"));
  result.q = BellmanQ(mdp, reward, result.v);
  result.expected_return = mdp.initial.dot(result.v);
  return result;
}

absl::StatusOr<Vector> DiscountedStateOccupancy(const FiniteMdp& mdp,
                                                ConstMatrixRef policy) {
  CRIRL_RETURN_IF_ERROR(mdp.Validate());
  CRIRL_RETURN_IF_ERROR(ValidatePolicy(mdp, policy));

  // The absorbing state gets d = 0: entering it ends the episode, so it is
  // never visited (it never appears in SampleEpisodes' data either). Without
  // this, it would collect gamma^t / (1 - gamma) of the absorbed mass and the
  // system would be singular for gamma = 1. mu^T V^pi = d^T r_pi still holds
  // because V^pi(absorbing) = 0.
  Vector mu = mdp.initial;
  if (mdp.absorbing_state >= 0) mu(mdp.absorbing_state) = 0.0;
  const SparseMatrix p_pi_t = PolicyTransitionMatrix(mdp, policy).transpose();
  return SolveDiscountedSystem(p_pi_t, mdp.gamma, mu,
                               "DiscountedStateOccupancy");
}

Matrix DeterministicPolicyMatrix(const std::vector<int32_t>& actions,
                                 int32_t num_actions) {
  Matrix policy =
      Matrix::Zero(static_cast<Eigen::Index>(actions.size()), num_actions);
  for (size_t s = 0; s < actions.size(); ++s) {
    // An out-of-range action leaves a zero row, which every consumer rejects
    // as "does not sum to 1" (this function cannot return a status).
    if (actions[s] >= 0 && actions[s] < num_actions) {
      policy(static_cast<Eigen::Index>(s), actions[s]) = 1.0;
    }
  }
  return policy;
}

absl::StatusOr<FiniteDataset> SampleEpisodes(const FiniteMdp& mdp,
                                             ConstMatrixRef policy,
                                             const SamplingOptions& options) {
  CRIRL_RETURN_IF_ERROR(mdp.Validate());
  CRIRL_RETURN_IF_ERROR(ValidatePolicy(mdp, policy));
  CRIRL_RETURN_IF_ERROR(options.Validate());
  if (mdp.absorbing_state >= 0 && mdp.initial(mdp.absorbing_state) > 0.0) {
    // Such an episode would have no steps, which ValidateDataset rejects.
    return absl::InvalidArgumentError(absl::StrCat(
        "initial[", mdp.absorbing_state, "]: ", mdp.initial(mdp.absorbing_state),
        " is positive, but episodes cannot start in the absorbing state"));
  }

  FiniteDataset dataset;
  dataset.num_states = mdp.num_states;
  dataset.num_actions = mdp.num_actions;
  dataset.gamma = mdp.gamma;
  dataset.episodes.resize(options.num_episodes);

  // Draw order per step: action, then next state; one initial-state draw per
  // episode. Each draw consumes exactly one 64-bit output of the engine.
  std::mt19937_64 rng(options.seed);
  for (Episode& episode : dataset.episodes) {
    int32_t s = SampleIndex(rng, mdp.num_states,
                            [&](int32_t i) { return mdp.initial(i); });
    episode.steps.reserve(options.horizon);
    for (int32_t t = 0; t < options.horizon; ++t) {
      const int32_t a = SampleIndex(rng, mdp.num_actions,
                                    [&](int32_t i) { return policy(s, i); });
      episode.steps.push_back(Step{s, a, mdp.reward(s, a)});
      const auto& row = Row(mdp, s, a);
      const int32_t k = SampleIndex(rng, static_cast<int32_t>(row.size()),
                                    [&](int32_t i) { return row[i].second; });
      const int32_t next = row[k].first;
      if (IsAbsorbing(mdp, next)) {
        episode.terminated = true;
        break;
      }
      s = next;
    }
  }
  return dataset;
}

}  // namespace crirl
