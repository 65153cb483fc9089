// The ECO-R projector's two sparse LU backends (core/eco_r_projector.h):
// UMFPACK (the default) against Eigen's SparseLU (the reference): the same
// complement dimension and the same projector and tr-proj reward to
// round-off, on continuous LQG (a kNN operator) and on Taxi (model-free and
// model-based operators).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <future>
#include <iostream>
#include <random>
#include <thread>
#include <vector>

#include <Eigen/QR>

#include "core/abandonable_call.h"
#include "core/continuous_crirl.h"
#include "core/crirl.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "gtest/gtest.h"
#include "tests/support/expert_data.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

class LqgBackendTest : public ::testing::TestWithParam<int> {};

// 1D: the slowly mixing neighbour chain makes A_TT ill-conditioned (see
// reduced_solver_test.cc), so two exact LUs agree to ~1e-6 in the reward;
// 2D: to 1e-9.
TEST_P(LqgBackendTest, UmfpackMatchesEigenSparseLu) {
  const int dim = GetParam();
  const lqg::LqgSpec spec = dim == 1 ? lqg::Spec1D() : lqg::Spec2DCoupled();
  const Matrix sigma = Matrix::Identity(dim, dim);
  auto data = testutil::SampleLqgExpert(spec, 1.0, /*num_episodes=*/30, /*seed=*/5);
  ASSERT_TRUE(data.ok()) << data.status();
  ContinuousCrIrlOptions o;
  o.covariance = sigma;
  o.projector.sparse_lu = SparseLuBackend::kEigen;
  auto eigen = SolveContinuous(*data, o);
  ASSERT_TRUE(eigen.ok()) << eigen.status();
  o.projector.sparse_lu = SparseLuBackend::kUmfpack;
  auto umfpack = SolveContinuous(*data, o);
  ASSERT_TRUE(umfpack.ok()) << umfpack.status();
  ASSERT_TRUE(eigen->summary.projector.has_value());
  ASSERT_TRUE(umfpack->summary.projector.has_value());
  EXPECT_EQ(umfpack->summary.projector->complement_dimension,
            eigen->summary.projector->complement_dimension);
  EXPECT_EQ(umfpack->summary.projector->num_closed_classes,
            eigen->summary.projector->num_closed_classes);
  std::cout << dim << "D LQG solve residual: UMFPACK " << umfpack->summary.projector->solve_residual
            << ", Eigen " << eigen->summary.projector->solve_residual << ", ||dR|| "
            << (umfpack->reward - eigen->reward).norm() << "\n";
  EXPECT_LT(umfpack->summary.projector->solve_residual,
            std::max(1e-12, 10 * eigen->summary.projector->solve_residual));
  EXPECT_LT((umfpack->reward - eigen->reward).norm(), dim == 1 ? 1e-5 : 1e-9);
  EXPECT_NEAR(umfpack->summary.reward_hessian_trace, eigen->summary.reward_hessian_trace,
              1e-9 * std::abs(eigen->summary.reward_hessian_trace));
}

INSTANTIATE_TEST_SUITE_P(Dimensions, LqgBackendTest, ::testing::Values(1, 2));

TEST(EcoRProjectorBackends, UmfpackMatchesEigenSparseLuOnTaxi) {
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
    o.projector.sparse_lu = SparseLuBackend::kUmfpack;
    auto umfpack = SolveFinite(data, &features, o);
    ASSERT_TRUE(umfpack.ok()) << umfpack.status();
    EXPECT_EQ(umfpack->summary.eco_r.dimension, eigen->summary.eco_r.dimension);
    EXPECT_LT((umfpack->reward - eigen->reward).norm(), 1e-9);
  }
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

// The transient LU runs on its own thread while the caller polls: a cancel
// that arrives while it runs returns Cancelled before the factorisation ends
// (the hook holds it until the test lets go), and the abandoned thread then
// finishes and frees its inputs.
TEST(EcoRProjectorCancel, CancelDuringTheTransientLuReturnsBeforeTheFactorisationEnds) {
  const ChainProblem p = RandomChain(2000, 11);
  const int32_t baseline = RunningAbandonableCalls();
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<bool> factorising{false}, hook_returned{false};
  EcoRProjectorOptions o;
  o.before_transient_factorization = [&factorising, &hook_returned, released] {
    factorising = true;
    released.wait();
    hook_returned = true;
  };
  std::vector<std::string> messages;
  auto proj = EcoRProjector::Create(p.op, p.range, o, [&](const Progress& progress) {
    messages.push_back(progress.message);
    return !factorising.load();  // cancel once the factorisation has started
  });
  EXPECT_THAT(proj.status(), StatusIs(absl::StatusCode::kCancelled));
  EXPECT_FALSE(hook_returned);  // the factorisation had not even left the hook
  EXPECT_EQ(RunningAbandonableCalls(), baseline + 1);
  ASSERT_FALSE(messages.empty());
  EXPECT_EQ(messages.back(), "transient block LU");
  release.set_value();
  // The abandoned thread factorises, then frees the block and its LU.
  while (RunningAbandonableCalls() > baseline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_TRUE(hook_returned);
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
