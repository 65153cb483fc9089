// A Boltzmann policy at some theta on a dataset, with D and the score matrix:
// what the Hessian-estimator and reward-selection tests start from.
// Heap-allocated: an estimator borrows policy, pairs and scores.
#ifndef CRIRL_TESTS_SUPPORT_SCORED_POLICY_H_
#define CRIRL_TESTS_SUPPORT_SCORED_POLICY_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <utility>

#include "core/base/types.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/trajectory.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/policy_hessian.h"
#include "gtest/gtest.h"

namespace crirl::testutil {

struct ScoredPolicy {
  FiniteDataset data;
  std::unique_ptr<BoltzmannPolicy> policy;
  Vector theta;
  std::unique_ptr<VisitedPairs> pairs;
  std::unique_ptr<ScoreMatrix> scores;
};

// Fills `p` from `data`: the eps-Boltzmann policy over `features`, theta
// as given or with N(0, 0.7^2) entries drawn from `seed`, D and the scores.
inline void ScorePolicy(FiniteDataset data, const Matrix& features, int32_t num_actions,
                        double eps, const std::optional<Vector>& theta, uint64_t seed,
                        ScoredPolicy* p) {
  p->data = std::move(data);
  auto policy = BoltzmannPolicy::Create(features, num_actions, eps);
  EXPECT_TRUE(policy.ok()) << policy.status();
  p->policy = std::make_unique<BoltzmannPolicy>(*std::move(policy));
  if (theta.has_value()) {
    p->theta = *theta;
  } else {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal(0.0, 0.7);
    p->theta.resize(p->policy->num_params());
    for (Eigen::Index i = 0; i < p->theta.size(); ++i) p->theta(i) = normal(rng);
  }
  p->pairs = std::make_unique<VisitedPairs>(VisitedPairs::FromDataset(p->data));
  p->scores = std::make_unique<ScoreMatrix>(ComputeScores(*p->policy, p->theta, *p->pairs));
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_SCORED_POLICY_H_
