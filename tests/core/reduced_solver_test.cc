// The reduced solver (core/steps/eco_r_projector.h, core/steps/hessian_subspace.h) against
// the dense reference path: same ECO-R dimension, same projector, same
// tr-proj reward, on real Taxi data (eps 0.1 and the L2-regularised eps 0
// expert, model-free and model-based) and on small MDPs that exercise the
// singular blocks (fully visited states) and the range(U) cap range(A^T) step.
#include <cmath>
#include <cstdint>
#include <iostream>
#include <optional>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "core/base/abandonable_call.h"
#include "core/continuous/continuous_crirl.h"
#include "core/crirl.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/eco_q.h"
#include "core/steps/eco_r.h"
#include "core/steps/eco_r_projector.h"
#include "core/steps/hessian_subspace.h"
#include "core/steps/policy_hessian.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/expert_data.h"
#include "tests/support/held_call.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

const FiniteDataset& TaxiData(double eps) {
  return testutil::CachedTaxiExpert(eps, /*num_episodes=*/100, /*seed=*/20240601).data;
}

CrIrlOptions Options(double eps, EcoRMode mode, SolverPath path) {
  CrIrlOptions o;
  o.eps = eps;
  o.eco_r.mode = mode;
  o.solver = path;
  o.completion.absorbing_state = taxi::kAbsorbingState;
  return o;
}

// Projector of the dense path (Psi Psi^T) vs the reduced one, on the same
// theta, delta and operator.
struct Comparison {
  int32_t dense_dimension = 0;
  int32_t reduced_dimension = 0;
  double projector_difference = 0.0;  // max |Psi Psi^T - P|
  EcoRProjectorSummary summary;
};

Comparison CompareProjectors(const SparseMatrix& op, const Matrix& scores, const Vector& delta) {
  Comparison c;
  auto eco_q = ComputeEcoQ(scores, delta, 0);
  EXPECT_TRUE(eco_q.ok()) << eco_q.status();
  auto eco_r = ComputeEcoR(op, eco_q->phi);
  EXPECT_TRUE(eco_r.ok()) << eco_r.status();
  auto range = ComputeScoreRange(scores, delta, 0);
  EXPECT_TRUE(range.ok()) << range.status();
  EXPECT_EQ(range->summary.policy_rank, eco_q->summary.policy_rank);
  auto proj = EcoRProjector::Create(op, range->range);
  EXPECT_TRUE(proj.ok()) << proj.status();
  const Eigen::Index n = op.rows();
  const Matrix dense = eco_r->psi * eco_r->psi.transpose();
  const Matrix reduced = proj->Apply(Matrix::Identity(n, n));
  c.dense_dimension = eco_r->summary.dimension;
  c.reduced_dimension = proj->dimension();
  c.projector_difference = (dense - reduced).cwiseAbs().maxCoeff();
  c.summary = proj->summary();
  return c;
}

class TaxiReducedTest : public ::testing::TestWithParam<std::tuple<double, EcoRMode>> {};

TEST_P(TaxiReducedTest, ProjectorAndTraceProjectionRewardMatchTheDensePath) {
  const auto [eps, mode] = GetParam();
  const FiniteDataset& data = TaxiData(eps);
  const Matrix features = taxi::Features();
  auto dense = SolveFinite(data, &features, Options(eps, mode, SolverPath::kDense));
  auto reduced = SolveFinite(data, &features, Options(eps, mode, SolverPath::kReduced));
  ASSERT_TRUE(dense.ok()) << dense.status();
  ASSERT_TRUE(reduced.ok()) << reduced.status();
  EXPECT_EQ(dense->summary.solver, SolverPath::kDense);
  EXPECT_EQ(reduced->summary.solver, SolverPath::kReduced);
  EXPECT_EQ(reduced->summary.selection.path, "reduced");
  ASSERT_TRUE(reduced->summary.projector.has_value());
  EXPECT_EQ(reduced->summary.eco_q.policy_rank, dense->summary.eco_q.policy_rank);
  EXPECT_EQ(reduced->summary.eco_r.dimension, dense->summary.eco_r.dimension);
  const double diff = (reduced->reward - dense->reward).norm();
  std::cout << "eps " << eps << " " << EcoRModeName(mode) << ": |D| "
            << dense->summary.num_pairs << ", ECO-R " << dense->summary.eco_r.dimension
            << ", closed classes " << reduced->summary.projector->num_closed_classes
            << ", solve residual " << reduced->summary.projector->solve_residual
            << ", ||R_reduced - R_dense|| = " << diff << "\n";
  EXPECT_LT(diff, 1e-8);
  ASSERT_TRUE(reduced->table.has_value() && dense->table.has_value());
  EXPECT_LT((*reduced->table - *dense->table).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_NEAR(reduced->summary.reward_hessian_trace, dense->summary.reward_hessian_trace,
              1e-8 * std::abs(dense->summary.reward_hessian_trace));

  // The projectors themselves, at the fitted theta.
  auto policy = BoltzmannPolicy::Create(features, taxi::kNumActions, eps);
  ASSERT_TRUE(policy.ok());
  const VisitedPairs pairs = VisitedPairs::FromDataset(data);
  const Matrix pi = policy->ProbabilityTable(dense->theta);
  const Vector delta =
      EstimateOccupancy(pairs, data, OccupancyEstimator::kStateTimesPolicy, pi);
  const ScoreMatrix scores = ComputeScores(*policy, dense->theta, pairs);
  const SparseMatrix op = mode == EcoRMode::kModelFree
                              ? ModelFreeShapingOperator(pairs, pi)
                              : ModelBasedBellmanOperator(pairs, data, pi);
  const Comparison c = CompareProjectors(op, scores.scores, delta);
  std::cout << "  projector difference " << c.projector_difference << "\n";
  EXPECT_EQ(c.reduced_dimension, c.dense_dimension);
  EXPECT_LT(c.projector_difference, 1e-7);
}

INSTANTIATE_TEST_SUITE_P(
    EpsAndMode, TaxiReducedTest,
    ::testing::Combine(::testing::Values(0.0, 0.1),
                       ::testing::Values(EcoRMode::kModelFree, EcoRMode::kModelBased)));

// A random softmax policy on a small MDP where some states have every action
// visited (singular blocks of A = I - pi_tilde) and the occupancy is the
// Monte Carlo one, so the score rows of a full block do not sum to zero and
// range(U) leaves range(A^T): the intersection step must drop directions.
TEST(ReducedProjector, MonteCarloOccupancyNeedsTheIntersectionStep) {
  const int32_t ns = 12, na = 3;
  FiniteDataset data;
  data.gamma = 0.9;
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int32_t> ds(0, ns - 1), da(0, na - 1);
  for (int32_t e = 0; e < 30; ++e) {
    Episode ep;
    for (int32_t t = 0; t < 8; ++t) {
      const int32_t s = ds(rng);
      // States 0-3 see every action, the rest only actions 0 and 1.
      const int32_t a = s < 4 ? da(rng) : da(rng) % 2;
      ep.steps.push_back({s, a});
    }
    data.episodes.push_back(ep);
  }
  data.num_states = ns;
  data.num_actions = na;
  auto policy = BoltzmannPolicy::CreateTabular(ns, na, 0.0);
  ASSERT_TRUE(policy.ok());
  Vector theta(policy->num_params());
  std::normal_distribution<double> nd(0.0, 0.7);
  for (Eigen::Index i = 0; i < theta.size(); ++i) theta(i) = nd(rng);
  const VisitedPairs pairs = VisitedPairs::FromDataset(data);
  const Matrix pi = policy->ProbabilityTable(theta);
  const ScoreMatrix scores = ComputeScores(*policy, theta, pairs);
  for (OccupancyEstimator occ :
       {OccupancyEstimator::kMonteCarlo, OccupancyEstimator::kStateTimesPolicy}) {
    const Vector delta = EstimateOccupancy(pairs, data, occ, pi);
    const SparseMatrix op = ModelFreeShapingOperator(pairs, pi);
    const Comparison c = CompareProjectors(op, scores.scores, delta);
    std::cout << "occupancy " << static_cast<int>(occ) << ": |D| " << pairs.size()
              << ", closed " << c.summary.num_closed_classes << ", dropped "
              << c.summary.intersection_dropped << ", dims " << c.dense_dimension << "/"
              << c.reduced_dimension << ", diff " << c.projector_difference << "\n";
    EXPECT_EQ(c.summary.num_closed_classes, 4);
    if (occ == OccupancyEstimator::kMonteCarlo) {
      EXPECT_GT(c.summary.intersection_dropped, 0);
    } else {
      // sum_a pi(a|s) grad log pi(a|s) = 0: nothing leaves range(A^T).
      EXPECT_EQ(c.summary.intersection_dropped, 0);
    }
    EXPECT_EQ(c.reduced_dimension, c.dense_dimension);
    EXPECT_LT(c.projector_difference, 1e-9);
  }
}

// Model-based: A = I - gamma P pi is always invertible (row sums <= gamma).
TEST(ReducedProjector, ModelBasedOperatorHasNoClosedClass) {
  const FiniteDataset& data = TaxiData(0.1);
  const Matrix features = taxi::Features();
  auto r = SolveFinite(data, &features,
                       Options(0.1, EcoRMode::kModelBased, SolverPath::kReduced));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.projector->num_closed_classes, 0);
  EXPECT_EQ(r->summary.projector->num_transient_pairs, r->summary.num_pairs);
  EXPECT_LT(r->summary.projector->solve_residual, 1e-10);
}

// The projector and Hessian terms of the reduced path on Taxi data.
struct SubspaceInputs {
  VisitedPairs pairs;
  std::optional<EcoRProjector> projector;
  std::optional<HessianEstimator> hessians;
};

SubspaceInputs TaxiSubspaceInputs(const FiniteDataset& data) {
  const Matrix features = taxi::Features();
  SubspaceInputs in;
  auto r = SolveFinite(data, &features,
                       Options(0.1, EcoRMode::kModelFree, SolverPath::kReduced));
  EXPECT_TRUE(r.ok()) << r.status();
  if (!r.ok()) return in;
  auto policy = BoltzmannPolicy::Create(features, taxi::kNumActions, 0.1);
  EXPECT_TRUE(policy.ok());
  in.pairs = VisitedPairs::FromDataset(data);
  const Matrix pi = policy->ProbabilityTable(r->theta);
  const Vector delta =
      EstimateOccupancy(in.pairs, data, OccupancyEstimator::kStateTimesPolicy, pi);
  const ScoreMatrix scores = ComputeScores(*policy, r->theta, in.pairs);
  auto range = ComputeScoreRange(scores.scores, delta, 0);
  EXPECT_TRUE(range.ok());
  auto proj = EcoRProjector::Create(ModelFreeShapingOperator(in.pairs, pi), range->range);
  EXPECT_TRUE(proj.ok());
  auto hess = HessianEstimator::Create(*policy, in.pairs, data, scores, int64_t{1} << 27, {});
  EXPECT_TRUE(hess.ok());
  if (proj.ok()) in.projector.emplace(*std::move(proj));
  if (hess.ok()) in.hessians.emplace(*std::move(hess));
  return in;
}

// The Hessian-relevant subspace: dimension <= N - 1, orthonormal basis, and
// its Hessians reproduce H(psi) for psi in span(Psi). Both Gram sides.
class HessianSubspaceSides : public ::testing::TestWithParam<SubspaceSide> {};

TEST_P(HessianSubspaceSides, BasisIsOrthonormalAndCarriesEveryHessian) {
  SubspaceInputs in = TaxiSubspaceInputs(TaxiData(0.1));
  ASSERT_TRUE(in.projector && in.hessians);
  const EcoRProjector* proj = &*in.projector;
  const HessianEstimator* hess = &*in.hessians;
  HessianSubspaceOptions so;
  so.side = GetParam();
  auto sub = ComputeHessianSubspace(*proj, *hess, so);
  ASSERT_TRUE(sub.ok()) << sub.status();
  std::cout << "dim S = " << sub->dimension() << " (N = " << hess->num_episodes()
            << ", |D| = " << hess->num_pairs() << ", ECO-R " << proj->dimension() << ")\n";
  EXPECT_EQ(sub->side, GetParam() == SubspaceSide::kAuto
                           ? (hess->num_pairs() < hess->num_episodes() ? SubspaceSide::kPairs
                                                                       : SubspaceSide::kEpisodes)
                           : GetParam());
  EXPECT_LE(sub->dimension(), hess->num_episodes() - 1);
  EXPECT_GT(sub->dimension(), hess->num_episodes() / 2);
  // Explicit basis vectors: orthonormal and inside span(Psi).
  const Matrix basis = proj->Apply(hess->HTimes(sub->coefficients));
  const Matrix gram = basis.transpose() * basis;
  EXPECT_LT((gram - Matrix::Identity(gram.rows(), gram.cols())).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((proj->Apply(basis) - basis).cwiseAbs().maxCoeff(), 1e-10);
  // A random reward in span(Psi): its Hessian equals that of its projection
  // onto S, expressed through the subspace Hessians.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> nd;
  Vector psi(in.pairs.size());
  for (Eigen::Index j = 0; j < psi.size(); ++j) psi(j) = nd(rng);
  psi = proj->Apply(psi);
  const Vector w = basis.transpose() * psi;
  Matrix h_sub = Matrix::Zero(hess->num_params(), hess->num_params());
  for (int32_t i = 0; i < sub->dimension(); ++i) h_sub += w(i) * sub->hessians[i];
  const Matrix h_direct = hess->Hessian(psi);
  EXPECT_LT((h_sub - h_direct).norm(), 1e-6 * h_direct.norm());
  // SubspaceReward maps weights back to the same reward.
  EXPECT_LT((SubspaceReward(*proj, *hess, *sub, w) - basis * w).norm(), 1e-10 * psi.norm());
}

INSTANTIATE_TEST_SUITE_P(Sides, HessianSubspaceSides,
                         ::testing::Values(SubspaceSide::kEpisodes, SubspaceSide::kPairs,
                                           SubspaceSide::kAuto));

// The two Gram sides span the same S: equal dimension, equal projector onto
// S, and Hessians related by the same rotation (sum_i H(s_i) (x) s_i agrees).
TEST(HessianSubspace, PairsAndEpisodesSidesGiveTheSameSubspace) {
  SubspaceInputs in = TaxiSubspaceInputs(TaxiData(0.1));
  ASSERT_TRUE(in.projector && in.hessians);
  HessianSubspaceOptions episodes, pairs;
  episodes.side = SubspaceSide::kEpisodes;
  pairs.side = SubspaceSide::kPairs;
  auto a = ComputeHessianSubspace(*in.projector, *in.hessians, episodes);
  auto b = ComputeHessianSubspace(*in.projector, *in.hessians, pairs);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->dimension(), b->dimension());
  const Matrix ba = in.projector->Apply(in.hessians->HTimes(a->coefficients));
  const Matrix bb = in.projector->Apply(in.hessians->HTimes(b->coefficients));
  EXPECT_LT((ba * ba.transpose() - bb * bb.transpose()).cwiseAbs().maxCoeff(), 1e-8);
  // The leading non-zero Gram eigenvalues agree.
  const int32_t d = a->dimension();
  EXPECT_LT((a->gram_eigenvalues.head(d) - b->gram_eigenvalues.head(d)).norm(),
            1e-8 * a->gram_eigenvalues.head(d).norm());
  // H(s) for s = a given reward in S, through each basis.
  const Vector target = ba.col(0) + 0.5 * ba.col(d - 1);
  const Vector wa = ba.transpose() * target, wb = bb.transpose() * target;
  Matrix ha = Matrix::Zero(in.hessians->num_params(), in.hessians->num_params());
  Matrix hb = ha;
  for (int32_t i = 0; i < d; ++i) {
    ha += wa(i) * a->hessians[i];
    hb += wb(i) * b->hessians[i];
  }
  EXPECT_LT((ha - hb).norm(), 1e-7 * ha.norm());
}

// The Gram step runs on its own thread while progress is polled: a cancel
// that arrives while it runs returns Cancelled before it ends, and the
// abandoned thread then finishes and frees its copies.
TEST(HessianSubspace, CancelDuringTheEigendecompositionReturnsBeforeItEnds) {
  SubspaceInputs in = TaxiSubspaceInputs(TaxiData(0.1));
  ASSERT_TRUE(in.projector && in.hessians);
  testutil::HeldCall held;
  HessianSubspaceOptions so;
  so.before_eigendecomposition = held.Hook();
  std::vector<std::string> messages;
  auto sub = ComputeHessianSubspace(*in.projector, *in.hessians, so, [&](const Progress& p) {
    messages.push_back(p.message);
    return !held.started();
  });
  EXPECT_THAT(sub.status(), StatusIs(absl::StatusCode::kCancelled));
  EXPECT_FALSE(held.returned());
  EXPECT_EQ(held.running(), 1);
  ASSERT_FALSE(messages.empty());
  EXPECT_THAT(messages.back(), HasSubstr("Hessian-relevant subspace: eigendecomposition"));
  held.ReleaseAndWait();
  EXPECT_TRUE(held.returned());
}

// Forming the Gram matrix polls between blocks of columns on the caller's
// thread: a refusal there returns Cancelled without starting a thread.
TEST(HessianSubspace, CancelWhileFormingTheGramMatrixStartsNoThread) {
  SubspaceInputs in = TaxiSubspaceInputs(TaxiData(0.1));
  ASSERT_TRUE(in.projector && in.hessians);
  const int32_t baseline = RunningAbandonableCalls();
  for (SubspaceSide side : {SubspaceSide::kEpisodes, SubspaceSide::kPairs}) {
    HessianSubspaceOptions so;
    so.side = side;
    std::string seen;
    auto sub = ComputeHessianSubspace(*in.projector, *in.hessians, so, [&](const Progress& p) {
      seen = p.message;
      return false;
    });
    EXPECT_THAT(sub.status(), StatusIs(absl::StatusCode::kCancelled));
    EXPECT_THAT(seen, HasSubstr("-square Gram matrix"));
    EXPECT_THAT(seen, ::testing::Not(HasSubstr("eigendecomposition")));
    EXPECT_EQ(RunningAbandonableCalls(), baseline);
  }
}

// With a callback that never cancels, the threaded Gram step gives the same
// subspace as the inline one, bit for bit, and the Hessian loop is polled.
TEST(HessianSubspace, PolledComputationMatchesTheInlineOne) {
  SubspaceInputs in = TaxiSubspaceInputs(TaxiData(0.1));
  ASSERT_TRUE(in.projector && in.hessians);
  auto direct = ComputeHessianSubspace(*in.projector, *in.hessians, {});
  int hessian_polls = 0;
  auto polled = ComputeHessianSubspace(*in.projector, *in.hessians, {}, [&](const Progress& p) {
    if (p.message.find("Hessian-relevant subspace: Hessian ") == 0) ++hessian_polls;
    return true;
  });
  ASSERT_TRUE(direct.ok() && polled.ok());
  EXPECT_EQ(direct->coefficients, polled->coefficients);
  ASSERT_EQ(direct->hessians.size(), polled->hessians.size());
  for (size_t i = 0; i < direct->hessians.size(); ++i)
    EXPECT_EQ(direct->hessians[i], polled->hessians[i]);
  EXPECT_EQ(hessian_polls, (direct->dimension() + 7) / 8);
}

TEST(ReducedProjector, RejectsOperatorsThatAreNotIMinusSubstochastic) {
  SparseMatrix op(2, 2);
  op.insert(0, 0) = 1.0;
  op.insert(0, 1) = 0.5;  // T(0, 1) = -0.5 < 0
  op.insert(1, 1) = 1.0;
  auto r = EcoRProjector::Create(op, Matrix::Zero(2, 0));
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(r.status().message(), HasSubstr("negative entry"));
  auto bad_rows = EcoRProjector::Create(op, Matrix::Zero(3, 0));
  EXPECT_THAT(bad_rows.status(), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(ReducedSolver, TraceHeuristicNeedsTheDensePath) {
  const FiniteDataset& data = TaxiData(0.1);
  const Matrix features = taxi::Features();
  CrIrlOptions o = Options(0.1, EcoRMode::kModelFree, SolverPath::kReduced);
  o.selection.criterion = Criterion::kTraceHeuristic;
  auto r = SolveFinite(data, &features, o);
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(r.status().message(), HasSubstr("dense"));
  EXPECT_EQ(ResolveSolverPath(SolverPath::kAuto, Criterion::kTraceHeuristic), SolverPath::kDense);
  EXPECT_EQ(ResolveSolverPath(SolverPath::kAuto, Criterion::kTraceProjection),
            SolverPath::kReduced);
}

TEST(ReducedSolver, DensePathIsRefusedAboveItsLimit) {
  const FiniteDataset& data = TaxiData(0.1);
  const Matrix features = taxi::Features();
  CrIrlOptions o = Options(0.1, EcoRMode::kModelFree, SolverPath::kDense);
  o.max_dense_pairs = 50;
  auto r = SolveFinite(data, &features, o);
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kResourceExhausted));
  EXPECT_THAT(r.status().message(), HasSubstr("max_dense_pairs = 50"));
  o.solver = SolverPath::kReduced;
  EXPECT_TRUE(SolveFinite(data, &features, o).ok());
}

// Continuous data (1D and 2D LQG, 20 trajectories of 100 steps): the
// state-neighbour averaging operator is row-stochastic, so A = I - pi_tilde
// is singular on every closed class of that Markov chain.
class LqgReducedTest : public ::testing::TestWithParam<int> {};

TEST_P(LqgReducedTest, ReducedMatchesDenseOnTwentyTrajectories) {
  const int dim = GetParam();
  const lqg::LqgSpec spec = testutil::LqgSpecOfDim(dim);
  const Matrix sigma = Matrix::Identity(dim, dim);
  auto data = testutil::SampleLqgExpert(spec, 1.0, /*num_episodes=*/20, /*seed=*/2017);
  ASSERT_TRUE(data.ok()) << data.status();
  ContinuousCrIrlOptions o;
  o.covariance = sigma;
  o.solver = SolverPath::kDense;
  auto dense = SolveContinuous(*data, o);
  o.solver = SolverPath::kReduced;
  auto reduced = SolveContinuous(*data, o);
  ASSERT_TRUE(dense.ok()) << dense.status();
  ASSERT_TRUE(reduced.ok()) << reduced.status();
  const auto& ps = *reduced->summary.projector;
  const double diff = (reduced->reward - dense->reward).norm();
  const double tr_dense = dense->summary.reward_hessian_trace;
  const double tr_reduced = reduced->summary.reward_hessian_trace;
  std::cout << dim << "D LQG: n " << reduced->summary.num_pairs << ", ECO-R dense "
            << dense->summary.eco_r.dimension << " reduced " << reduced->summary.eco_r.dimension
            << ", closed classes " << ps.num_closed_classes << " (transient "
            << ps.num_transient_pairs << "), dropped " << ps.intersection_dropped
            << ", residual " << ps.solve_residual << ", ||dR|| " << diff << ", traces "
            << tr_dense << " / " << tr_reduced << ", eco_r seconds dense "
            << dense->summary.seconds.at("eco_r") << " reduced "
            << reduced->summary.seconds.at("eco_r") << "\n";
  // The dense span is the exact one cut at a singular-value tolerance, so it
  // lies inside the reduced span: tr-proj's trace can only be lower on the
  // reduced path, and cos(R_reduced, R_dense) = ||P_d t|| / ||P t|| =
  // tr_dense / tr_reduced exactly.
  EXPECT_GE(reduced->summary.eco_r.dimension, dense->summary.eco_r.dimension);
  EXPECT_LE(tr_reduced, tr_dense * (1.0 - 1e-12) + 1e-12 * std::abs(tr_dense));
  EXPECT_NEAR(reduced->reward.dot(dense->reward), tr_dense / tr_reduced, 1e-6);
  if (dim == 2) {
    // 2D: the spectrum has a clear gap and both paths agree exactly.
    EXPECT_EQ(reduced->summary.eco_r.dimension, dense->summary.eco_r.dimension);
    EXPECT_LT(diff, 1e-8);
    EXPECT_NEAR(tr_reduced, tr_dense, 1e-8 * std::abs(tr_dense));
  } else {
    // 1D: the slowly mixing neighbour chain has singular values of A Phi all
    // the way down (dense dimension 1976 at 1e-6, 1984 at 1e-12; reduced 1987
    // = n - 13 closed classes); the rewards still nearly coincide.
    EXPECT_GT(reduced->reward.dot(dense->reward), 0.99);
  }
  // Under the default auto path the continuous solver runs reduced.
  o.solver = SolverPath::kAuto;
  auto def = SolveContinuous(*data, o);
  ASSERT_TRUE(def.ok());
  EXPECT_EQ(def->summary.solver, SolverPath::kReduced);
}

INSTANTIATE_TEST_SUITE_P(Dimensions, LqgReducedTest, ::testing::Values(1, 2));

// 200 trajectories (2e4 samples) are refused by the dense path and solved by
// the reduced one; the reward still has negative curvature at k_ML.
TEST(ReducedSolver, TwentyThousandLqgSamples) {
  const Matrix sigma = Matrix::Identity(1, 1);
  auto data = testutil::SampleLqgExpert(lqg::Spec1D(), 1.0, /*num_episodes=*/200, /*seed=*/5);
  ASSERT_TRUE(data.ok()) << data.status();
  ContinuousCrIrlOptions o;
  o.covariance = sigma;
  o.solver = SolverPath::kDense;
  EXPECT_THAT(SolveContinuous(*data, o).status(), StatusIs(absl::StatusCode::kResourceExhausted));
  o.solver = SolverPath::kAuto;
  auto r = SolveContinuous(*data, o);
  ASSERT_TRUE(r.ok()) << r.status();
  std::cout << "2e4 samples: ECO-R " << r->summary.eco_r.dimension << ", Hessian "
            << r->summary.reward_hessian_eigenvalues(0) << ", total "
            << r->summary.seconds.at("total") << " s\n";
  EXPECT_EQ(r->summary.num_pairs, 20000);
  EXPECT_LT(r->summary.reward_hessian_eigenvalues(0), 0.0);
  // Model-free ECO-R on continuous data: the estimated gradient is small but
  // not zero (caveat 4 of the reduction note); it is reported.
  EXPECT_TRUE(std::isfinite(r->summary.first_order_residual));
  EXPECT_GT(r->summary.eco_r.dimension, 19000);
  o.max_reduced_samples = 1000;
  EXPECT_THAT(SolveContinuous(*data, o).status(), StatusIs(absl::StatusCode::kResourceExhausted));
}

}  // namespace
}  // namespace crirl
