// TR-opt and ME-opt (thesis 4.5.1-4.5.2) inside CR-IRL: the reduced path's
// SDP over the Hessian-relevant subspace S gives the same optimum as the
// dense path's SDP over the whole ECO-R basis, the dense result does not move
// when that basis is rotated, and on 2D LQG (thesis 5.3.5, Tables 5.5-5.6)
// the criteria order their own objectives as they must.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <iostream>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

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
#include "core/steps/policy_hessian.h"
#include "core/steps/reward_selection.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/expert_data.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

ContinuousDataset LqgData(const lqg::LqgSpec& spec, int32_t episodes, uint64_t seed,
                          double variance) {
  auto data = testutil::SampleLqgExpert(spec, variance, episodes, seed);
  EXPECT_TRUE(data.ok()) << data.status();
  return data.ok() ? *std::move(data) : ContinuousDataset();
}

ContinuousCrIrlOptions LqgOptions(int dim, double variance, Criterion c, SolverPath path) {
  ContinuousCrIrlOptions o;
  o.covariance = variance * Matrix::Identity(dim, dim);
  if (dim == 2) o.gain = GainStructure::kDiagonal;  // (5.4): K = diag(k)
  o.selection.criterion = c;
  o.solver = path;
  return o;
}

// Dense SDP over ~1996 ECO-R Hessians vs reduced SDP over dim S <= 19.
TEST(SdpSelection, ReducedAndDenseAgreeOnTwoDimensionalLqg) {
  const ContinuousDataset data = LqgData(lqg::Spec2DIndependent(), 20, 2017, 0.01);
  for (Criterion c : {Criterion::kTraceOpt, Criterion::kMaxEigenvalueOpt}) {
    auto dense = SolveContinuous(data, LqgOptions(2, 0.01, c, SolverPath::kDense));
    auto reduced = SolveContinuous(data, LqgOptions(2, 0.01, c, SolverPath::kReduced));
    ASSERT_TRUE(dense.ok()) << dense.status();
    ASSERT_TRUE(reduced.ok()) << reduced.status();
    ASSERT_TRUE(dense->summary.selection.sdp.has_value());
    ASSERT_TRUE(reduced->summary.selection.sdp.has_value());
    const SdpSummary& sd = *dense->summary.selection.sdp;
    const SdpSummary& sr = *reduced->summary.selection.sdp;
    std::cout << CriterionName(c) << ": dense " << sd.num_weights << " weights, objective "
              << std::setprecision(10) << sd.objective << " in " << sd.seconds
              << " s; reduced dim S " << reduced->summary.selection.subspace_dimension
              << ", objective " << sr.objective << " in " << sr.seconds << " s\n";
    std::cout << "  ECO-R dimension dense " << dense->summary.eco_r.dimension << ", reduced "
              << reduced->summary.eco_r.dimension << "\n";
    EXPECT_EQ(sd.num_weights, dense->summary.eco_r.dimension);
    EXPECT_LE(reduced->summary.selection.subspace_dimension, 19);
    // The dense span is the exact span cut at a singular-value tolerance (the
    // neighbour chain's spectrum has no gap, as in 1D): the reduced optimum is
    // at least as good and, measured, within 7e-4 relative (1e-5 would hold
    // with equal dimensions).
    EXPECT_LE(sr.objective, sd.objective + 1e-6 * std::abs(sd.objective));
    EXPECT_NEAR(sr.objective, sd.objective, 2e-3 * std::abs(sd.objective));
    if (dense->summary.eco_r.dimension == reduced->summary.eco_r.dimension) {
      EXPECT_NEAR(sr.objective, sd.objective, 1e-5 * std::abs(sd.objective));
    }
    EXPECT_NEAR(reduced->summary.reward_hessian_trace, sr.trace, 1e-6 * std::abs(sr.trace));
    // Feasibility of the returned reward: negative semidefinite Hessian.
    EXPECT_LE(reduced->summary.reward_hessian_eigenvalues.maxCoeff(),
              1e-6 * std::abs(reduced->summary.reward_hessian_trace));
  }
}

// Taxi (eps 0.1, 20 episodes to keep the k ~ 200 SDPs small): the dense SDP
// over the ECO-R basis, the same on a randomly rotated basis, and the reduced
// SDP over S reach the same outcome. On Taxi that outcome is degenerate, as
// the reduction note measured: blocked-to-zero directions plus a family of
// ~200 x 200 Hessians that holds no non-zero negative semidefinite member, so
// TR-opt's optimum is w = 0 and every path reports FailedPrecondition rather
// than returning a zero reward.
TEST(SdpSelection, TaxiOutcomeIsBasisFreeAndMatchesTheReducedPath) {
  auto sampled = testutil::SampleTaxiExpert(0.1, /*num_episodes=*/20, /*seed=*/99);
  ASSERT_TRUE(sampled.ok()) << sampled.status();
  const FiniteDataset& data = sampled->data;
  const Matrix features = taxi::Features();
  CrIrlOptions o;
  o.eps = 0.1;
  o.completion.absorbing_state = taxi::kAbsorbingState;
  o.selection.criterion = Criterion::kTraceOpt;
  o.solver = SolverPath::kReduced;
  auto reduced = SolveFinite(data, &features, o);
  o.solver = SolverPath::kDense;
  auto dense = SolveFinite(data, &features, o);
  auto tr_proj = SolveFinite(data, &features, CrIrlOptions{.eps = 0.1});
  ASSERT_TRUE(tr_proj.ok()) << tr_proj.status();
  auto policy = BoltzmannPolicy::Create(features, taxi::kNumActions, 0.1);
  ASSERT_TRUE(policy.ok());
  const VisitedPairs pairs = VisitedPairs::FromDataset(data);
  const Matrix pi = policy->ProbabilityTable(tr_proj->theta);
  const Vector delta = EstimateOccupancy(pairs, data, OccupancyEstimator::kStateTimesPolicy, pi);
  const ScoreMatrix scores = ComputeScores(*policy, tr_proj->theta, pairs);
  auto eco_q = ComputeEcoQ(scores.scores, delta, 0);
  ASSERT_TRUE(eco_q.ok());
  auto eco_r = ComputeEcoR(ModelFreeShapingOperator(pairs, pi), eco_q->phi);
  ASSERT_TRUE(eco_r.ok());
  auto hess = HessianEstimator::Create(*policy, pairs, data, scores, int64_t{1} << 27, {});
  ASSERT_TRUE(hess.ok());
  const Eigen::Index p = eco_r->psi.cols();
  std::mt19937_64 rng(1);
  std::normal_distribution<double> nd;
  Matrix g(p, p);
  for (Eigen::Index i = 0; i < g.size(); ++i) g.data()[i] = nd(rng);
  const Matrix rot = Eigen::HouseholderQR<Matrix>(g).householderQ() * Matrix::Identity(p, p);
  SelectionOptions sel;
  sel.criterion = Criterion::kTraceOpt;
  auto rotated = SelectReward(eco_r->psi * rot, *hess, sel);
  std::cout << "Taxi-20 tr-opt, p = " << p << ": reduced " << reduced.status() << "\n  dense "
            << dense.status() << "\n  rotated " << rotated.status() << "\n";
  for (const absl::Status& st : {reduced.status(), dense.status(), rotated.status()}) {
    EXPECT_THAT(st, StatusIs(absl::StatusCode::kFailedPrecondition));
    EXPECT_THAT(st.message(), HasSubstr("no non-zero reward in S has a negative semidefinite"));
  }
}

// Thesis 5.3.5: per case, the three criteria on the same data. Each SDP is
// optimal for its own objective, so whatever the data:
//   tr(TR-opt) <= tr(ME-opt)  (ME-opt's reward is TR-opt-feasible),
//   lambda_max(ME-opt) <= lambda_max(TR-opt).
// The table (mean over seeds) is printed for docs/results.md.
TEST(SdpSelection, TwoDimensionalLqgCriteriaTables) {
  struct Row {
    std::vector<double> l1, l2, tr;
  };
  for (int which = 0; which < 2; ++which) {
    const lqg::LqgSpec spec = which == 0 ? lqg::Spec2DIndependent() : lqg::Spec2DCoupled();
    Row rows[3];
    const Criterion crit[3] = {Criterion::kMaxEigenvalueOpt, Criterion::kTraceOpt,
                               Criterion::kTraceHeuristic};
    int heu_failures = 0;
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      const ContinuousDataset data = LqgData(spec, 20, seed, 0.01);
      double tr[3] = {0, 0, 0}, lmax[3] = {0, 0, 0};
      for (int c = 0; c < 3; ++c) {
        auto r = SolveContinuous(data, LqgOptions(2, 0.01, crit[c], SolverPath::kAuto));
        if (crit[c] == Criterion::kTraceHeuristic && !r.ok()) {
          ++heu_failures;
          continue;
        }
        ASSERT_TRUE(r.ok()) << CriterionName(crit[c]) << ": " << r.status();
        const Vector& ev = r->summary.reward_hessian_eigenvalues;
        rows[c].l1.push_back(ev(0));
        rows[c].l2.push_back(ev(1));
        rows[c].tr.push_back(ev.sum());
        tr[c] = ev.sum();
        lmax[c] = ev(1);
      }
      EXPECT_LE(tr[1], tr[0] * (1.0 - 1e-6));  // negative traces: TR-opt lower
      EXPECT_LE(lmax[0], lmax[1] + 1e-6 * std::abs(lmax[1]));
    }
    auto mean = [](const std::vector<double>& v) {
      double s = 0;
      for (double x : v) s += x;
      return v.empty() ? std::nan("") : s / v.size();
    };
    std::cout << "2D LQG case (" << (which == 0 ? 'a' : 'b') << "), 20 trajectories, mean of "
              << 3 << " seeds (eigenvalues increasing):\n";
    const char* names[3] = {"ME-opt", "TR-opt", "TR-heu"};
    for (int c = 0; c < 3; ++c)
      std::cout << "| " << names[c] << " | " << mean(rows[c].l1) << " | " << mean(rows[c].l2)
                << " | " << mean(rows[c].tr) << " |\n";
    std::cout << "TR-heu failures (filter kept nothing): " << heu_failures << "\n";
  }
}

}  // namespace
}  // namespace crirl
