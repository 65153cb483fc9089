// The ECO-R projector's two sparse LU backends (core/eco_r_projector.h):
// UMFPACK (the default) against Eigen's SparseLU (the reference): the same
// complement dimension and the same projector and tr-proj reward to
// round-off, on continuous LQG (a kNN operator) and on Taxi (model-free and
// model-based operators).
#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>

#include "core/continuous_crirl.h"
#include "core/crirl.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "gtest/gtest.h"
#include "tests/support/expert_data.h"

namespace crirl {
namespace {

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

}  // namespace
}  // namespace crirl
