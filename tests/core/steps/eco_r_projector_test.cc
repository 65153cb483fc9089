// The ECO-R projector's sparse LU backends (core/steps/eco_r_projector.h): KLU (the
// default) and UMFPACK against Eigen's SparseLU (the reference): the same
// complement dimension and the same projector and tr-proj reward to
// round-off, on continuous LQG (a kNN operator) and on Taxi (model-free and
// model-based operators); T = I - A given directly against A; and the
// cancel of a running transient-block factorisation.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/QR>

#include "core/base/abandonable_call.h"
#include "core/base/status_macros.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/gaussian_policy.h"
#include "core/crirl.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/steps/eco_r_projector.h"
#include "gtest/gtest.h"
#include "tests/support/continuous_solve.h"
#include "tests/support/expert_data.h"
#include "tests/support/held_call.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

class LqgBackendTest
    : public ::testing::TestWithParam<std::tuple<int, SparseLuBackend>> {};

const char* BackendName(SparseLuBackend b) {
  return b == SparseLuBackend::kKlu ? "KLU" : b == SparseLuBackend::kUmfpack ? "UMFPACK" : "Eigen";
}

// 1D: the slowly mixing neighbour chain makes A_TT ill-conditioned (see
// reduced_solver_test.cc), so two exact LUs agree to ~1e-6 in the reward;
// 2D: to 1e-9.
TEST_P(LqgBackendTest, MatchesEigenSparseLu) {
  const auto [dim, backend] = GetParam();
  const lqg::LqgSpec spec = dim == 1 ? lqg::Spec1D() : lqg::Spec2DCoupled();
  const Matrix sigma = Matrix::Identity(dim, dim);
  auto data = testutil::SampleLqgExpert(spec, 1.0, /*num_episodes=*/30, /*seed=*/5);
  ASSERT_TRUE(data.ok()) << data.status();
  ContinuousCrIrlOptions o;
  o.covariance = sigma;
  o.projector.sparse_lu = SparseLuBackend::kEigen;
  auto eigen = testutil::SolveContinuousWithProjector(*data, o);
  ASSERT_TRUE(eigen.ok()) << eigen.status();
  o.projector.sparse_lu = backend;
  auto other = testutil::SolveContinuousWithProjector(*data, o);
  ASSERT_TRUE(other.ok()) << other.status();
  EXPECT_EQ(other->summary.projector->complement_dimension,
            eigen->summary.projector->complement_dimension);
  EXPECT_EQ(other->summary.projector->num_closed_classes,
            eigen->summary.projector->num_closed_classes);
  std::cout << dim << "D LQG solve residual: " << BackendName(backend) << " "
            << other->summary.projector->solve_residual << ", Eigen "
            << eigen->summary.projector->solve_residual << ", ||dR|| "
            << (other->reward - eigen->reward).norm() << "\n";
  EXPECT_LT(other->summary.projector->solve_residual,
            std::max(1e-12, 10 * eigen->summary.projector->solve_residual));
  EXPECT_LT((other->reward - eigen->reward).norm(), dim == 1 ? 1e-5 : 1e-9);
  EXPECT_NEAR(other->summary.reward_hessian_trace, eigen->summary.reward_hessian_trace,
              1e-9 * std::abs(eigen->summary.reward_hessian_trace));
}

INSTANTIATE_TEST_SUITE_P(
    DimensionsAndBackends, LqgBackendTest,
    ::testing::Combine(::testing::Values(1, 2),
                       ::testing::Values(SparseLuBackend::kKlu, SparseLuBackend::kUmfpack)));

TEST(EcoRProjectorBackends, KluAndUmfpackMatchEigenSparseLuOnTaxi) {
  auto sampled = testutil::SampleTaxiExpert(0.1, /*num_episodes=*/80, /*seed=*/3);
  ASSERT_TRUE(sampled.ok()) << sampled.status();
  const FiniteDataset& data = sampled->data;
  const Matrix features = taxi::Features();
  for (EcoRMode mode : {EcoRMode::kModelFree, EcoRMode::kModelBased}) {
    SCOPED_TRACE(mode == EcoRMode::kModelFree ? "model-free" : "model-based");
    CrIrlOptions o;
    o.eps = 0.1;
    o.eco_r.mode = mode;
    o.solver = SolverPath::kReduced;
    o.projector.sparse_lu = SparseLuBackend::kEigen;
    auto eigen = SolveFinite(data, &features, o);
    ASSERT_TRUE(eigen.ok()) << eigen.status();
    for (SparseLuBackend backend : {SparseLuBackend::kKlu, SparseLuBackend::kUmfpack}) {
      SCOPED_TRACE(BackendName(backend));
      o.projector.sparse_lu = backend;
      auto other = SolveFinite(data, &features, o);
      ASSERT_TRUE(other.ok()) << other.status();
      EXPECT_EQ(other->summary.eco_r.dimension, eigen->summary.eco_r.dimension);
      EXPECT_LT((other->reward - eigen->reward).norm(), 1e-9);
    }
  }
}

// The kNN value-averaging operator T (ValueAveragingOperator) of the linear
// Gaussian policy (covariance I, full gain, every parameter `theta_value`) on
// `num_episodes` LQG expert episodes of dimension `dim` sampled with `seed`,
// the operator A = I - T, and the stacked states they are built on.
struct LqgAveraging {
  Matrix states;
  SparseMatrix averaging;  // T
  SparseMatrix op;         // A = I - T
};

absl::StatusOr<LqgAveraging> LqgAveragingOperator(int dim, int32_t num_episodes, uint64_t seed,
                                                  double theta_value) {
  CRIRL_ASSIGN_OR_RETURN(
      const ContinuousDataset data,
      testutil::SampleLqgExpert(testutil::LqgSpecOfDim(dim), 1.0, num_episodes, seed));
  ContinuousCrIrlOptions o;
  o.covariance = Matrix::Identity(dim, dim);
  CRIRL_ASSIGN_OR_RETURN(const GaussianLinearPolicy policy,
                         GaussianLinearPolicy::Create(o.covariance, dim, GainStructure::kFull));
  LqgAveraging out;
  out.states = data.StackedStates();
  const Vector theta = Vector::Constant(policy.num_params(), theta_value);
  CRIRL_ASSIGN_OR_RETURN(out.averaging, ValueAveragingOperator(policy, theta, out.states,
                                                               data.StackedActions(), o, nullptr));
  SparseMatrix ident(out.states.rows(), out.states.rows());
  ident.setIdentity();
  out.op = ident - out.averaging;
  return out;
}

// CreateFromTransition(T) is Create(I - T) without the copies: the same
// projector to round-off (the diagonal 1 - (1 - T_jj) is where they differ),
// on a kNN operator with closed classes and on a random chain.
TEST(EcoRProjectorTransition, TransitionInputMatchesOperatorInput) {
  auto knn = LqgAveragingOperator(2, /*num_episodes=*/20, /*seed=*/9, /*theta_value=*/-0.3);
  ASSERT_TRUE(knn.ok()) << knn.status();
  const SparseMatrix& averaging = knn->averaging;
  const SparseMatrix& op = knn->op;
  const Eigen::Index n = knn->states.rows();
  std::mt19937 rng(4);
  std::normal_distribution<double> normal;
  Matrix g(n, 4);
  for (Eigen::Index i = 0; i < g.size(); ++i) g.data()[i] = normal(rng);
  const Matrix range = Eigen::HouseholderQR<Matrix>(g).householderQ() * Matrix::Identity(n, 4);
  auto from_op = EcoRProjector::Create(op, range);
  ASSERT_TRUE(from_op.ok()) << from_op.status();
  auto from_t = EcoRProjector::CreateFromTransition(RowSparseMatrix(averaging), range);
  ASSERT_TRUE(from_t.ok()) << from_t.status();
  EXPECT_GT(from_t->summary().num_closed_classes, 0);
  EXPECT_GT(from_t->summary().num_transient_pairs, 0);
  EXPECT_EQ(from_t->summary().complement_dimension, from_op->summary().complement_dimension);
  EXPECT_EQ(from_t->summary().num_closed_classes, from_op->summary().num_closed_classes);
  const Matrix y = Matrix::Identity(n, n);
  EXPECT_LT((from_t->Apply(y) - from_op->Apply(y)).cwiseAbs().maxCoeff(), 1e-10);
}

// The banded order (1D samples sorted by state: the transient block
// assembled in that order and factorised by KLU as given, no BTF / AMD)
// against index order with KLU's own ordering, and against Eigen's SparseLU:
// the same classes and the same projector to round-off, on a 1D LQG kNN
// operator with closed classes and ties (every episode starts at s0).
TEST(EcoRProjectorTransition, BandedOrderMatchesIndexOrder) {
  auto knn = LqgAveragingOperator(1, /*num_episodes=*/40, /*seed=*/3, /*theta_value=*/-0.4);
  ASSERT_TRUE(knn.ok()) << knn.status();
  const SparseMatrix& averaging = knn->averaging;
  const SparseMatrix& op = knn->op;
  const Matrix& states = knn->states;
  const Eigen::Index n = states.rows();
  std::vector<uint32_t> order(static_cast<size_t>(n));
  for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&states](uint32_t a, uint32_t b) { return states(a, 0) < states(b, 0); });
  // U = orth(A^T g) lies in range(A^T): nothing is dropped from the
  // intersection, so the particular solutions go through the transient LU.
  std::mt19937 rng(8);
  std::normal_distribution<double> normal;
  Matrix g(n, 2);
  for (Eigen::Index i = 0; i < g.size(); ++i) g.data()[i] = normal(rng);
  const Matrix atg = op.transpose() * g;
  const Matrix range = Eigen::HouseholderQR<Matrix>(atg).householderQ() * Matrix::Identity(n, 2);
  auto index_order = EcoRProjector::CreateFromTransition(RowSparseMatrix(averaging), range);
  ASSERT_TRUE(index_order.ok()) << index_order.status();
  auto banded =
      EcoRProjector::CreateFromTransition(RowSparseMatrix(averaging), range, {}, {}, order);
  ASSERT_TRUE(banded.ok()) << banded.status();
  EcoRProjectorOptions ignore;
  ignore.use_banded_order = false;
  auto ignored =
      EcoRProjector::CreateFromTransition(RowSparseMatrix(averaging), range, ignore, {}, order);
  ASSERT_TRUE(ignored.ok()) << ignored.status();
  EcoRProjectorOptions eigen_options;
  eigen_options.sparse_lu = SparseLuBackend::kEigen;
  auto eigen = EcoRProjector::CreateFromTransition(RowSparseMatrix(averaging), range,
                                                   eigen_options, {}, order);
  ASSERT_TRUE(eigen.ok()) << eigen.status();
  EXPECT_TRUE(banded->summary().given_order);
  EXPECT_FALSE(index_order->summary().given_order);
  EXPECT_FALSE(ignored->summary().given_order);
  EXPECT_FALSE(eigen->summary().given_order);  // Eigen's SparseLU orders by COLAMD anyway
  EXPECT_GT(banded->summary().num_closed_classes, 0);
  EXPECT_GT(banded->summary().num_transient_pairs, 0);
  EXPECT_EQ(banded->summary().num_transient_pairs, index_order->summary().num_transient_pairs);
  EXPECT_EQ(banded->summary().num_closed_classes, index_order->summary().num_closed_classes);
  EXPECT_EQ(banded->summary().complement_dimension,
            index_order->summary().complement_dimension);
  EXPECT_EQ(banded->summary().intersection_dropped, 0);
  EXPECT_EQ(index_order->summary().intersection_dropped, 0);
  Matrix y(n, 8);
  for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] = normal(rng);
  const Matrix reference = index_order->Apply(y);
  const double banded_diff = (banded->Apply(y) - reference).cwiseAbs().maxCoeff();
  const double eigen_diff = (eigen->Apply(y) - reference).cwiseAbs().maxCoeff();
  std::cout << "1D LQG, n = " << n << ": |P y| max diff vs KLU in index order: banded KLU "
            << banded_diff << ", Eigen SparseLU " << eigen_diff << "; solve residual banded "
            << banded->summary().solve_residual << ", index order "
            << index_order->summary().solve_residual << ", Eigen "
            << eigen->summary().solve_residual << "\n";
  EXPECT_EQ((ignored->Apply(y) - reference).cwiseAbs().maxCoeff(), 0.0);
  // The slowly mixing 1D neighbour chain makes A_TT ill-conditioned: any two
  // exact LUs differ well above 1e-10 here (KLU vs Eigen by ~3e-5 at this
  // size). The banded order must be no further from KLU's index order than
  // the reference LU is, and solve as accurately.
  EXPECT_LT(banded_diff, 2.0 * std::max(eigen_diff, 1e-12));
  EXPECT_LT(banded->summary().solve_residual,
            10.0 * std::max(index_order->summary().solve_residual, 1e-13));
}

// A = I - T for a random sub-stochastic chain: rows i < n - 1 spread 0.9 of
// their mass over up to three later samples (transient), the last sample is
// absorbing (one closed class). A random orthonormal U of rank 3.
struct ChainProblem {
  SparseMatrix op;
  Matrix range;
};

ChainProblem RandomChain(int32_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.1, 1.0);
  std::vector<Eigen::Triplet<double>> trip;
  for (int32_t i = 0; i < n; ++i) {
    trip.emplace_back(i, i, 1.0);
    if (i == n - 1) {
      trip.emplace_back(i, i, -1.0);
      continue;
    }
    const int32_t width = std::min(3, n - 1 - i);
    std::vector<double> w(width);
    double sum = 0.0;
    for (double& x : w) sum += (x = unit(rng));
    for (int32_t q = 0; q < width; ++q) trip.emplace_back(i, i + 1 + q, -0.9 * w[q] / sum);
  }
  ChainProblem p;
  p.op.resize(n, n);
  p.op.setFromTriplets(trip.begin(), trip.end());
  std::normal_distribution<double> normal;
  Matrix g(n, 3);
  for (Eigen::Index i = 0; i < g.size(); ++i) g.data()[i] = normal(rng);
  p.range = Eigen::HouseholderQR<Matrix>(g).householderQ() * Matrix::Identity(n, 3);
  return p;
}

TEST(EcoRProjectorTransition, BandedOrderMustBeAPermutation) {
  const ChainProblem p = RandomChain(6, 2);
  SparseMatrix ident(6, 6);
  ident.setIdentity();
  const RowSparseMatrix t = SparseMatrix(ident - p.op);
  const std::vector<uint32_t> short_order = {0, 1, 2};
  EXPECT_THAT(EcoRProjector::CreateFromTransition(RowSparseMatrix(t), p.range, {}, {}, short_order)
                  .status(),
              StatusIs(absl::StatusCode::kInvalidArgument));
  const std::vector<uint32_t> repeated = {0, 1, 2, 3, 4, 4};
  EXPECT_THAT(
      EcoRProjector::CreateFromTransition(RowSparseMatrix(t), p.range, {}, {}, repeated).status(),
      StatusIs(absl::StatusCode::kInvalidArgument));
  const std::vector<uint32_t> reversed = {5, 4, 3, 2, 1, 0};
  auto ok = EcoRProjector::CreateFromTransition(RowSparseMatrix(t), p.range, {}, {}, reversed);
  ASSERT_TRUE(ok.ok()) << ok.status();
  auto reference = EcoRProjector::Create(p.op, p.range);
  ASSERT_TRUE(reference.ok()) << reference.status();
  const Matrix y = Matrix::Identity(6, 6);
  EXPECT_LT((ok->Apply(y) - reference->Apply(y)).cwiseAbs().maxCoeff(), 1e-12);
}

// A random chain, its transition T = I - A, and a shuffled order of its
// pairs (seeded by order_seed).
struct ShuffledChain {
  ChainProblem problem;
  RowSparseMatrix transition;
  std::vector<uint32_t> order;
};

ShuffledChain RandomShuffledChain(int32_t n, uint32_t seed, uint32_t order_seed) {
  ShuffledChain c{RandomChain(n, seed), {}, std::vector<uint32_t>(n)};
  SparseMatrix ident(n, n);
  ident.setIdentity();
  c.transition = RowSparseMatrix(SparseMatrix(ident - c.problem.op));
  for (int32_t i = 0; i < n; ++i) c.order[i] = static_cast<uint32_t>(i);
  std::shuffle(c.order.begin(), c.order.end(), std::mt19937(order_seed));
  return c;
}

// CreateFromBandedTransition takes P^T T P itself: the same projector, bit
// for bit, as CreateFromTransition relabelling T by the same order, and with
// use_banded_order = false the same as T in index order.
TEST(EcoRProjectorTransition, BandedTransitionIsTheRelabelledTransition) {
  const int32_t n = 60;
  const auto [p, t, order] = RandomShuffledChain(n, 3, 4);
  std::vector<uint32_t> rank(n);
  for (int32_t q = 0; q < n; ++q) rank[order[q]] = static_cast<uint32_t>(q);
  std::vector<Eigen::Triplet<double>> trip;
  for (int32_t i = 0; i < n; ++i)
    for (RowSparseMatrix::InnerIterator it(t, i); it; ++it)
      trip.emplace_back(rank[i], rank[it.col()], it.value());
  RowSparseMatrix banded(n, n);
  banded.setFromTriplets(trip.begin(), trip.end());

  auto relabelling = EcoRProjector::CreateFromTransition(RowSparseMatrix(t), p.range, {}, {}, order);
  ASSERT_TRUE(relabelling.ok()) << relabelling.status();
  auto given = EcoRProjector::CreateFromBandedTransition(RowSparseMatrix(banded), order, p.range);
  ASSERT_TRUE(given.ok()) << given.status();
  EXPECT_TRUE(given->summary().given_order);
  const Matrix y = Matrix::Identity(n, n);
  EXPECT_EQ((given->Apply(y) - relabelling->Apply(y)).cwiseAbs().maxCoeff(), 0.0);

  EcoRProjectorOptions ignore;
  ignore.use_banded_order = false;
  auto index_order = EcoRProjector::CreateFromTransition(RowSparseMatrix(t), p.range);
  ASSERT_TRUE(index_order.ok()) << index_order.status();
  auto back = EcoRProjector::CreateFromBandedTransition(RowSparseMatrix(banded), order, p.range,
                                                        ignore);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_FALSE(back->summary().given_order);
  EXPECT_EQ((back->Apply(y) - index_order->Apply(y)).cwiseAbs().maxCoeff(), 0.0);

  EXPECT_THAT(EcoRProjector::CreateFromBandedTransition(RowSparseMatrix(banded), {}, p.range)
                  .status(),
              StatusIs(absl::StatusCode::kInvalidArgument));
  // Errors name the caller's pairs: a negative entry of pair 7's row.
  RowSparseMatrix negative = banded;
  negative.coeffRef(rank[7], rank[7]) = -0.5;
  const absl::Status bad =
      EcoRProjector::CreateFromBandedTransition(std::move(negative), order, p.range).status();
  EXPECT_THAT(bad, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_NE(bad.message().find("at (7, 7)"), std::string::npos) << bad.message();
}

// form_complement_basis = false keeps the complement's reflectors instead of
// forming Q_y: the same projector and the same Q^T y (dense and sparse y)
// to round-off, in index order and in a banded order (the reflectors then
// live in the relabelled order), with a closed class (Mu) beside Q_y.
TEST(EcoRProjectorComplement, ReflectorsGiveTheFormedBasisProjector) {
  const int32_t n = 60;
  const auto [p, t, order] = RandomShuffledChain(n, 5, 6);
  EcoRProjectorOptions reflectors;
  reflectors.form_complement_basis = false;
  const Matrix y = Matrix::Identity(n, n);
  SparseMatrix sparse_y(n, 2);
  sparse_y.insert(3, 0) = 1.5;
  sparse_y.insert(40, 1) = -2.0;
  for (bool banded : {false, true}) {
    SCOPED_TRACE(banded ? "banded order" : "index order");
    const std::span<const uint32_t> o = banded ? std::span<const uint32_t>(order)
                                               : std::span<const uint32_t>();
    auto formed = EcoRProjector::CreateFromTransition(RowSparseMatrix(t), p.range, {}, {}, o);
    ASSERT_TRUE(formed.ok()) << formed.status();
    auto kept = EcoRProjector::CreateFromTransition(RowSparseMatrix(t), p.range, reflectors, {}, o);
    ASSERT_TRUE(kept.ok()) << kept.status();
    EXPECT_GT(kept->summary().num_closed_classes, 0);
    EXPECT_EQ(kept->summary().complement_dimension, formed->summary().complement_dimension);
    EXPECT_EQ(kept->dimension(), formed->dimension());
    const Matrix p_kept = kept->Apply(y);
    EXPECT_LT((p_kept - formed->Apply(y)).cwiseAbs().maxCoeff(), 1e-13);
    // Still an orthogonal projector of rank dimension().
    EXPECT_LT((p_kept * p_kept - p_kept).cwiseAbs().maxCoeff(), 1e-13);
    EXPECT_LT((p_kept - p_kept.transpose()).cwiseAbs().maxCoeff(), 1e-13);
    EXPECT_NEAR(p_kept.trace(), kept->dimension(), 1e-12);
    EXPECT_LT((kept->ComplementTransposeTimes(y) - formed->ComplementTransposeTimes(y))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-13);
    EXPECT_LT((kept->ComplementTransposeTimes(sparse_y) -
               formed->ComplementTransposeTimes(sparse_y))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-13);
  }
}

// The transient LU runs on its own thread while the caller polls: a cancel
// that arrives while it runs returns Cancelled before the factorisation ends
// (the hook holds it until the test lets go), and the abandoned thread then
// finishes and frees its inputs.
TEST(EcoRProjectorCancel, CancelDuringTheTransientLuReturnsBeforeTheFactorisationEnds) {
  const ChainProblem p = RandomChain(2000, 11);
  testutil::HeldCall held;
  EcoRProjectorOptions o;
  o.before_transient_factorization = held.Hook();
  std::vector<std::string> messages;
  auto proj = EcoRProjector::Create(p.op, p.range, o, [&](const Progress& progress) {
    messages.push_back(progress.message);
    return !held.started();  // cancel once the factorisation has started
  });
  EXPECT_THAT(proj.status(), StatusIs(absl::StatusCode::kCancelled));
  EXPECT_FALSE(held.returned());  // the factorisation had not even left the hook
  EXPECT_EQ(held.running(), 1);
  ASSERT_FALSE(messages.empty());
  EXPECT_EQ(messages.back(), "transient block LU");
  // The abandoned thread factorises, then frees the block and its LU.
  held.ReleaseAndWait();
  EXPECT_TRUE(held.returned());
}

// With a callback that never cancels, the threaded LU and solves give the
// projector the direct (callback-free) path gives, bit for bit.
TEST(EcoRProjectorCancel, ThreadedFactorisationGivesTheSameProjector) {
  const ChainProblem p = RandomChain(500, 12);
  bool hook_ran = false;
  EcoRProjectorOptions o;
  o.before_transient_factorization = [&hook_ran] { hook_ran = true; };
  auto direct = EcoRProjector::Create(p.op, p.range, o);
  ASSERT_TRUE(direct.ok()) << direct.status();
  EXPECT_FALSE(hook_ran);  // no callback: the LU ran inline
  int polls = 0;
  auto threaded = EcoRProjector::Create(p.op, p.range, o, [&polls](const Progress&) {
    ++polls;
    return true;
  });
  ASSERT_TRUE(threaded.ok()) << threaded.status();
  EXPECT_TRUE(hook_ran);
  EXPECT_GT(polls, 0);
  EXPECT_EQ(threaded->summary().num_transient_pairs, 499);
  EXPECT_EQ(threaded->summary().num_closed_classes, 1);
  const Matrix y = Matrix::Identity(500, 500);
  EXPECT_EQ(threaded->Apply(y), direct->Apply(y));
}

}  // namespace
}  // namespace crirl
