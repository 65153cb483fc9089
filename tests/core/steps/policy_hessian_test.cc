// The structured finite Hessian estimator (HessianEstimator::Create) against
// the per-episode reference it replaced (HessianConstruction::kPerEpisode,
// which forms every M_e): the same g_e, tr(M_e), w_e = ||M_e||^2, trace functional, Hessians
// and gradient to round-off, on Taxi (sparse one-hot groups of features), a
// random MDP with tabular features (disjoint supports) and one with dense
// random features (both ||B_e||^2 forms: short and long episodes); and the
// Hessian-vector products tr-heu's Lanczos runs use.
#include <cmath>
#include <cstdint>
#include <optional>
#include <random>
#include <vector>

#include "core/crirl.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/policy_hessian.h"
#include "gtest/gtest.h"
#include "tests/support/random_mdp.h"
#include "tests/support/scored_policy.h"

namespace crirl {
namespace {

using Problem = testutil::ScoredPolicy;

std::unique_ptr<Problem> MakeProblem(const FiniteMdp& mdp, ConstMatrixRef expert,
                                     const Matrix& features, double eps, int32_t episodes,
                                     int32_t horizon, uint64_t seed) {
  auto p = std::make_unique<Problem>();
  SamplingOptions so;
  so.num_episodes = episodes;
  so.horizon = horizon;
  so.seed = seed;
  auto data = SampleEpisodes(mdp, expert, so);
  EXPECT_TRUE(data.ok()) << data.status();
  testutil::ScorePolicy(*std::move(data), features, mdp.num_actions, eps, std::nullopt, seed + 1,
                        p.get());
  return p;
}

double RelativeDiff(ConstMatrixRef a, ConstMatrixRef b) {
  const double scale = std::max(a.norm(), b.norm());
  return scale > 0.0 ? (a - b).norm() / scale : 0.0;
}

// Compares the structured estimator (uncached and cached) with the
// per-episode reference on random rewards.
void ExpectMatchesReference(const Problem& p) {
  auto structured = HessianEstimator::Create(*p.policy, *p.pairs, p.data, *p.scores, 0, {});
  ASSERT_TRUE(structured.ok()) << structured.status();
  auto cached = HessianEstimator::Create(*p.policy, *p.pairs, p.data, *p.scores,
                                         int64_t{1} << 27, {});
  ASSERT_TRUE(cached.ok()) << cached.status();
  auto reference = HessianEstimator::Create(*p.policy, *p.pairs, p.data, *p.scores,
                                            int64_t{1} << 27, {}, HessianConstruction::kPerEpisode);
  ASSERT_TRUE(reference.ok()) << reference.status();
  EXPECT_FALSE(structured->cached());
  EXPECT_TRUE(cached->cached());
  EXPECT_TRUE(reference->cached());
  EXPECT_LT(RelativeDiff(structured->episode_scores(), reference->episode_scores()), 1e-13);
  // Independently of the estimator's sparse bookkeeping: S's row j is the
  // policy's score grad log pi(a_j | s_j) on the active parameters, and g_e
  // is the sum of its steps' scores (eq. 2.39's sum_t grad log pi).
  const ScoreMatrix& s = *p.scores;
  for (int32_t j = 0; j < p.pairs->size(); ++j) {
    const Vector full = p.policy->Score(p.theta, p.pairs->state(j), p.pairs->action(j));
    for (size_t c = 0; c < s.active_params.size(); ++c) {
      ASSERT_NEAR(s.scores(j, static_cast<Eigen::Index>(c)), full(s.active_params[c]),
                  1e-14 * std::max(1.0, full.cwiseAbs().maxCoeff()))
          << "pair " << j << " param " << s.active_params[c];
    }
  }
  for (int32_t e = 0; e < reference->num_episodes(); ++e) {
    Vector g = Vector::Zero(s.scores.cols());
    for (const Step& st : p.data.episodes[e].steps)
      g += s.scores.row(p.pairs->Find(st.state, st.action)).transpose();
    ASSERT_LT(RelativeDiff(structured->episode_scores().col(e), g), 1e-14) << "episode " << e;
  }
  // w_e = ||M_e||^2 from the factored form vs from the formed M_e.
  for (int32_t e = 0; e < reference->num_episodes(); ++e) {
    const Matrix m = reference->EpisodeMatrix(e);
    ASSERT_NEAR(structured->episode_weights()(e), m.squaredNorm(), 1e-11 * m.squaredNorm())
        << "episode " << e;
    ASSERT_LT(RelativeDiff(cached->EpisodeMatrix(e), m), 1e-14) << "episode " << e;
  }
  EXPECT_LT(RelativeDiff(structured->episode_weights(), reference->episode_weights()), 1e-12);
  EXPECT_LT(RelativeDiff(structured->trace_functional(), reference->trace_functional()),
            1e-12);
  EXPECT_LT(RelativeDiff(structured->mean_visits(), reference->mean_visits()), 1e-12);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 3; ++trial) {
    Vector psi(p.pairs->size());
    for (Eigen::Index j = 0; j < psi.size(); ++j) psi(j) = normal(rng);
    const Matrix h_ref = reference->Hessian(psi);
    EXPECT_LT(RelativeDiff(structured->Hessian(psi), h_ref), 1e-11) << "trial " << trial;
    EXPECT_LT(RelativeDiff(cached->Hessian(psi), h_ref), 1e-11) << "trial " << trial;
    EXPECT_NEAR(structured->Hessian(psi).trace(), structured->trace_functional().dot(psi),
                1e-10 * h_ref.norm());
    EXPECT_LT(RelativeDiff(structured->Gradient(psi), reference->Gradient(psi)), 1e-12);
  }
  // Products (tr-heu's Lanczos runs): H_i v without forming H_i on the
  // structured estimator, from formed H_i on the others.
  Matrix psi_block(p.pairs->size(), 5);
  for (Eigen::Index j = 0; j < psi_block.size(); ++j) psi_block.data()[j] = normal(rng);
  const Matrix coeffs = reference->HTransposeTimes(psi_block);
  for (const HessianEstimator* est : {&*structured, &*cached, &*reference}) {
    HessianEstimator::Products products = est->MakeProducts(coeffs);
    ASSERT_EQ(products.size(), 5);
    ASSERT_EQ(products.num_params(), reference->num_params());
    for (int32_t i = 0; i < 5; ++i) {
      const Matrix h_ref = reference->Combine(coeffs.col(i));
      Vector v(h_ref.rows()), out(h_ref.rows());
      for (Eigen::Index j = 0; j < v.size(); ++j) v(j) = normal(rng);
      products.Apply(i, v, out);
      EXPECT_LT(RelativeDiff(out, h_ref * v), 1e-12) << "column " << i;
    }
  }
}

TEST(StructuredHessian, MatchesPerEpisodeReferenceOnTaxi) {
  taxi::ExpertOptions eo;
  eo.eps = 0.1;
  auto expert = taxi::MakeExpert(eo);
  ASSERT_TRUE(expert.ok()) << expert.status();
  auto p = MakeProblem(expert->mdp, expert->policy, taxi::Features(), 0.1, 60, taxi::kHorizon,
                       11);
  ExpectMatchesReference(*p);
}

TEST(StructuredHessian, MatchesPerEpisodeReferenceWithTabularFeatures) {
  const FiniteMdp mdp = testutil::TwoSuccessorMdp(40, 3, 5);
  const Matrix uniform = Matrix::Constant(40, 3, 1.0 / 3);
  auto p = MakeProblem(mdp, uniform, Matrix::Identity(40, 40), 0.2, 30, 60, 5);
  ExpectMatchesReference(*p);
}

// Dense features: short episodes take the Gram form of ||B_e||^2 (q^2 < q
// nnz^2), long ones the accumulated blocks.
TEST(StructuredHessian, MatchesPerEpisodeReferenceWithDenseFeatures) {
  const FiniteMdp mdp = testutil::TwoSuccessorMdp(150, 4, 9);
  const Matrix uniform = Matrix::Constant(150, 4, 0.25);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  Matrix features(150, 5);
  for (Eigen::Index i = 0; i < features.size(); ++i) features.data()[i] = normal(rng);
  for (int32_t horizon : {8, 300}) {
    for (double eps : {0.0, 0.3}) {
      SCOPED_TRACE(testing::Message() << "horizon " << horizon << " eps " << eps);
      auto p = MakeProblem(mdp, uniform, features, eps, 25, horizon, 17);
      ExpectMatchesReference(*p);
    }
  }
}

TEST(StructuredHessian, CancelledByProgressCallback) {
  const FiniteMdp mdp = testutil::TwoSuccessorMdp(40, 3, 5);
  const Matrix uniform = Matrix::Constant(40, 3, 1.0 / 3);
  auto p = MakeProblem(mdp, uniform, Matrix::Identity(40, 40), 0.2, 30, 60, 5);
  int calls = 0;
  auto h = HessianEstimator::Create(*p->policy, *p->pairs, p->data, *p->scores, 0,
                                    [&calls](const Progress& progress) {
                                      EXPECT_EQ(progress.phase, "hessian");
                                      ++calls;
                                      return false;
                                    });
  EXPECT_EQ(h.status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(calls, 1);
}

// The blocked, polled h^T psi (tr-heu's coefficients, the pairs side of the
// Hessian-relevant subspace) equals the one-shot product, polls once per
// block, and stops at the first poll that fails.
TEST(StructuredHessian, BlockedHTransposeTimesMatchesOneShotAndStopsOnPoll) {
  const FiniteMdp mdp = testutil::TwoSuccessorMdp(40, 3, 5);
  const Matrix uniform = Matrix::Constant(40, 3, 1.0 / 3);
  auto p = MakeProblem(mdp, uniform, Matrix::Identity(40, 40), 0.2, 30, 60, 5);
  auto h = HessianEstimator::Create(*p->policy, *p->pairs, p->data, *p->scores, 0, {});
  ASSERT_TRUE(h.ok()) << h.status();
  std::mt19937_64 rng(9);
  std::normal_distribution<double> normal;
  Matrix psi(p->pairs->size(), 11);
  for (Eigen::Index i = 0; i < psi.size(); ++i) psi.data()[i] = normal(rng);
  const Matrix one_shot = h->HTransposeTimes(psi);
  ASSERT_EQ(one_shot.rows(), h->num_episodes());
  int polls = 0;
  auto blocked = h->HTransposeTimes(psi, 4, [&polls] {
    ++polls;
    return absl::OkStatus();
  });
  ASSERT_TRUE(blocked.ok()) << blocked.status();
  EXPECT_EQ(polls, 3);  // columns 0-3, 4-7, 8-10
  EXPECT_LT(RelativeDiff(*blocked, one_shot), 1e-15);
  polls = 0;
  auto stopped = h->HTransposeTimes(psi, 4, [&polls] {
    return ++polls == 2 ? absl::CancelledError("stop") : absl::OkStatus();
  });
  EXPECT_EQ(stopped.status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(polls, 2);
}

}  // namespace
}  // namespace crirl
