// TR-opt (thesis eq. 4.17) and ME-opt (4.5.1) as DSDP semidefinite programs:
// hand-solved cases, brute force over the unit disk, basis rotation,
// blocked-to-zero directions, infeasible and degenerate cases.
#include "core/steps/sdp_criteria.h"

#include <cmath>
#include <cstdint>
#include <iomanip>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/held_call.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

Matrix RandomSymmetric(int64_t k, std::mt19937_64& rng, double scale = 1.0) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix a(k, k);
  for (int64_t i = 0; i < k; ++i) {
    for (int64_t j = 0; j < k; ++j) a(i, j) = normal(rng);
  }
  return scale * (a + a.transpose()) / std::sqrt(2.0 * k);
}

Matrix RandomOrthogonal(int64_t n, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix a(n, n);
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t j = 0; j < n; ++j) a(i, j) = normal(rng);
  }
  Eigen::HouseholderQR<Matrix> qr(a);
  return qr.householderQ() * Matrix::Identity(n, n);
}

// Negative definite with eigenvalues in [-2, -0.5].
Matrix RandomNegativeDefinite(int64_t k, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.5, 2.0);
  Vector d(k);
  for (int64_t i = 0; i < k; ++i) d(i) = -u(rng);
  const Matrix q = RandomOrthogonal(k, rng);
  return q * d.asDiagonal() * q.transpose();
}

Matrix Combine(const std::vector<Matrix>& h, const Vector& w) {
  Matrix out = Matrix::Zero(h[0].rows(), h[0].cols());
  for (size_t i = 0; i < h.size(); ++i) out += w(i) * h[i];
  return out;
}

double LambdaMax(const Matrix& a) {
  Eigen::SelfAdjointEigenSolver<Matrix> es(a, Eigen::EigenvaluesOnly);
  return es.eigenvalues()(a.rows() - 1);
}

// H_i' = sum_j q(j, i) H_j.
std::vector<Matrix> Rotate(const std::vector<Matrix>& h, const Matrix& q) {
  std::vector<Matrix> out;
  for (int64_t i = 0; i < q.cols(); ++i) out.push_back(Combine(h, q.col(i)));
  return out;
}

TEST(SdpCriterion, NamesRoundTripAndUnknownIsInvalidArgument) {
  for (SdpCriterion c : {SdpCriterion::kTraceOpt, SdpCriterion::kMaxEigenvalueOpt}) {
    auto parsed = ParseSdpCriterion(SdpCriterionName(c));
    ASSERT_TRUE(parsed.ok()) << parsed.status();
    EXPECT_EQ(*parsed, c);
  }
  EXPECT_EQ(SdpCriterionName(SdpCriterion::kTraceOpt), "tr-opt");
  EXPECT_EQ(SdpCriterionName(SdpCriterion::kMaxEigenvalueOpt), "me-opt");
  EXPECT_THAT(ParseSdpCriterion("tr-heu").status(), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(SdpOptions, RejectsNegativeEpsilonAndBadTolerances) {
  SdpOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.epsilon = -1e-3;
  EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  o = SdpOptions();
  o.gap_tolerance = 0.0;
  EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  o = SdpOptions();
  o.max_iterations = 0;
  EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(SecondOrderSdp, RejectsRaggedAndAsymmetricInput) {
  std::vector<Matrix> h = {Matrix::Identity(2, 2), Matrix::Identity(3, 3)};
  EXPECT_EQ(SolveSecondOrderSdp(h, SdpCriterion::kTraceOpt).status().code(),
            absl::StatusCode::kInvalidArgument);
  Matrix a = Matrix::Zero(2, 2);
  a(0, 1) = 1.0;
  EXPECT_EQ(SolveSecondOrderSdp({a}, SdpCriterion::kTraceOpt).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SolveSecondOrderSdp({}, SdpCriterion::kTraceOpt).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// H_1 = diag(-3, 1), H_2 = diag(0, -1): H(w) = diag(-3 w1, w1 - w2), NSD iff
// w2 >= w1 >= 0. tr H(w) = -2 w1 - w2: the unconstrained minimiser (2, 1)/sqrt5
// is indefinite, so TR-opt sits on w1 = w2: w = (1, 1)/sqrt2, tr = -3/sqrt2.
// ME-opt equalises -3 w1 = w1 - w2: w = (1, 4)/sqrt17, lambda_max = -3/sqrt17.
std::vector<Matrix> DiagonalCase() {
  Matrix h1 = Vector::Map(std::vector<double>{-3.0, 1.0}.data(), 2).asDiagonal();
  Matrix h2 = Vector::Map(std::vector<double>{0.0, -1.0}.data(), 2).asDiagonal();
  return {h1, h2};
}

// Solves DiagonalCase() with `criterion` (printed as `name`) into *r, prints
// the solve next to its exact objective, and expects the hand solution: the
// objective `exact` (to 1e-7) at weights (w0, w1) (to 1e-6).
void SolveDiagonalCase(SdpCriterion criterion, const char* name, double exact, double w0,
                       double w1, absl::StatusOr<SdpResult>* r) {
  *r = SolveSecondOrderSdp(DiagonalCase(), criterion);
  ASSERT_TRUE(r->ok()) << r->status();
  const SdpSummary& sum = (*r)->summary;
  std::cout << std::setprecision(10) << name << " diagonal: w = " << (*r)->weights.transpose()
            << " objective = " << sum.objective << " (exact " << exact
            << ") gap = " << sum.relative_gap << " its = " << sum.iterations << " "
            << sum.termination << "\n";
  EXPECT_NEAR(sum.objective, exact, 1e-7);
  EXPECT_NEAR((*r)->weights(0), w0, 1e-6);
  EXPECT_NEAR((*r)->weights(1), w1, 1e-6);
}

TEST(SecondOrderSdp, TraceOptMatchesHandSolvedDiagonalCase) {
  absl::StatusOr<SdpResult> r;
  ASSERT_NO_FATAL_FAILURE(SolveDiagonalCase(SdpCriterion::kTraceOpt, "tr-opt",
                                            -3.0 / std::sqrt(2.0), 1.0 / std::sqrt(2.0),
                                            1.0 / std::sqrt(2.0), &r));
  EXPECT_TRUE(r->summary.feasible);
  EXPECT_TRUE(r->summary.converged);
  EXPECT_EQ(r->summary.blocked_dimension, 0);
  EXPECT_EQ(r->summary.hessian_map_rank, 2);
  EXPECT_NEAR(r->summary.primal_objective, r->summary.objective, 1e-6);
  EXPECT_LE(r->summary.dual_objective, r->summary.primal_objective + 1e-9);
}

// Progress is reported from the set-up and while DSDP runs (on its own
// thread); a refusal during the set-up stops the solve there.
TEST(SecondOrderSdp, ProgressIsReportedAndCancelStopsTheSolve) {
  int calls = 0;
  auto counted = SolveSecondOrderSdp(DiagonalCase(), SdpCriterion::kTraceOpt, {},
                                     [&](const Progress& p) {
                                       EXPECT_EQ(p.phase, "select");
                                       ++calls;
                                       return true;
                                     });
  ASSERT_TRUE(counted.ok()) << counted.status();
  EXPECT_GE(calls, 2);  // sum_i H_i^2 and the packing, at least
  EXPECT_GT(counted->summary.iterations, 2);
  auto direct = SolveSecondOrderSdp(DiagonalCase(), SdpCriterion::kTraceOpt);
  ASSERT_TRUE(direct.ok());
  EXPECT_EQ(counted->weights, direct->weights);  // threaded = inline, bit for bit
  int before_stop = 0;
  auto cancelled = SolveSecondOrderSdp(DiagonalCase(), SdpCriterion::kTraceOpt, {},
                                       [&](const Progress&) { return ++before_stop < 2; });
  EXPECT_EQ(cancelled.status().code(), absl::StatusCode::kCancelled) << cancelled.status();
  EXPECT_EQ(before_stop, 2) << "the solve stops at the first poll after the refusal";
}

// DSDP has no callback inside an iteration, so it runs on a thread of its
// own: a cancel while it runs returns Cancelled at once (the hook holds the
// solve), the abandoned solve stops at its next iteration and releases the
// DSDP lock, so the next solve goes ahead.
TEST(SecondOrderSdp, CancelDuringTheDsdpSolveReturnsBeforeItEnds) {
  testutil::HeldCall held;
  SdpOptions o;
  o.before_solve = held.Hook();
  std::string last_message;
  auto r = SolveSecondOrderSdp(DiagonalCase(), SdpCriterion::kTraceOpt, o,
                               [&](const Progress& p) {
                                 last_message = p.message;
                                 return !held.started();
                               });
  EXPECT_EQ(r.status().code(), absl::StatusCode::kCancelled) << r.status();
  EXPECT_FALSE(held.returned());
  EXPECT_EQ(held.running(), 1);
  EXPECT_EQ(last_message, "semidefinite program, iteration 0");
  held.ReleaseAndWait();
  EXPECT_TRUE(held.returned());
  auto next = SolveSecondOrderSdp(DiagonalCase(), SdpCriterion::kTraceOpt);
  ASSERT_TRUE(next.ok()) << next.status();
  EXPECT_NEAR(next->summary.objective, -3.0 / std::sqrt(2.0), 1e-7);
}

TEST(SecondOrderSdp, MaxEigenvalueOptMatchesHandSolvedDiagonalCase) {
  absl::StatusOr<SdpResult> r;
  ASSERT_NO_FATAL_FAILURE(SolveDiagonalCase(SdpCriterion::kMaxEigenvalueOpt, "me-opt",
                                            -3.0 / std::sqrt(17.0), 1.0 / std::sqrt(17.0),
                                            4.0 / std::sqrt(17.0), &r));
  EXPECT_DOUBLE_EQ(r->summary.max_eigenvalue, r->summary.objective);
  EXPECT_NEAR(r->summary.weight_norm, 1.0, 1e-6);
}

// The best margin on the diagonal case is 3/sqrt17 = 0.7276 (the ME-opt
// value): epsilon = 0.72 is feasible, 0.75 is not.
TEST(SecondOrderSdp, EpsilonBeyondBestMarginIsFailedPreconditionNamingEpsilon) {
  SdpOptions o;
  o.epsilon = 0.72;
  for (SdpCriterion c : {SdpCriterion::kTraceOpt, SdpCriterion::kMaxEigenvalueOpt}) {
    auto ok = SolveSecondOrderSdp(DiagonalCase(), c, o);
    ASSERT_TRUE(ok.ok()) << ok.status();
    EXPECT_LE(ok->summary.max_eigenvalue, -0.72 + 1e-6);
  }
  o.epsilon = 0.75;
  for (SdpCriterion c : {SdpCriterion::kTraceOpt, SdpCriterion::kMaxEigenvalueOpt}) {
    auto bad = SolveSecondOrderSdp(DiagonalCase(), c, o);
    ASSERT_FALSE(bad.ok());
    std::cout << bad.status() << "\n";
    EXPECT_THAT(bad.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
    EXPECT_THAT(bad.status().message(), HasSubstr("H(w) + epsilon I <= 0"));
    EXPECT_THAT(bad.status().message(), HasSubstr("epsilon = 0.75"));
    EXPECT_THAT(bad.status().message(), HasSubstr("epsilon = 0"));
  }
}

// k = 1: H(w) = h^T w is a scalar, both criteria are the LP
// min h^T w on the unit ball (with h^T w <= -eps): w = -h/||h||.
TEST(SecondOrderSdp, ScalarHessiansAreTheLinearProgramOnTheBall) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int m = 999;
  std::vector<Matrix> h(m, Matrix(1, 1));
  Vector hv(m);
  for (int i = 0; i < m; ++i) h[i](0, 0) = hv(i) = 1e-3 * normal(rng);
  SdpOptions o;
  o.epsilon = 0.5 * hv.norm();
  for (SdpCriterion c : {SdpCriterion::kTraceOpt, SdpCriterion::kMaxEigenvalueOpt}) {
    auto r = SolveSecondOrderSdp(h, c, o);
    ASSERT_TRUE(r.ok()) << r.status();
    const double err = (r->weights + hv / hv.norm()).norm();
    std::cout << SdpCriterionName(c) << " k = 1, m = " << m << ": objective "
              << r->summary.objective << " vs -||h|| = " << -hv.norm() << ", ||w - w*|| = "
              << err << ", seconds " << r->summary.seconds << "\n";
    EXPECT_EQ(r->summary.hessian_map_rank, 1);
    EXPECT_NEAR(r->summary.objective / hv.norm(), -1.0, 1e-7);
    EXPECT_LT(err, 1e-4);
  }
  o.epsilon = 1.01 * hv.norm();
  auto bad = SolveSecondOrderSdp(h, SdpCriterion::kTraceOpt, o);
  EXPECT_THAT(bad.status(), StatusIs(absl::StatusCode::kFailedPrecondition)) << bad.status();
  EXPECT_THAT(bad.status().message(), HasSubstr("epsilon ="));
}

// Brute force over the unit disk for m = 2: a 401 x 401 grid, then (as both
// optima lie on the circle, ||w|| = 1 in 4.5.1) 2e6 angles refined locally.
double BruteForce(const std::vector<Matrix>& h, SdpCriterion c, double eps) {
  auto value = [&](double w1, double w2, double* out) {
    const Eigen::Matrix3d a = w1 * h[0] + w2 * h[1];
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(a, Eigen::EigenvaluesOnly);
    const double lmax = es.eigenvalues()(2);
    if (lmax > -eps) return false;
    *out = c == SdpCriterion::kTraceOpt ? a.trace() : lmax;
    return true;
  };
  double best = 0.0;  // w = 0 when eps = 0
  bool any = eps == 0.0;
  const int grid = 200;
  for (int i = -grid; i <= grid; ++i) {
    for (int j = -grid; j <= grid; ++j) {
      const double w1 = double(i) / grid, w2 = double(j) / grid;
      double val = 0.0;
      if (w1 * w1 + w2 * w2 <= 1.0 && value(w1, w2, &val) && (!any || val < best)) {
        best = val;
        any = true;
      }
    }
  }
  const int angles = 2000000;
  double best_angle = 0.0, circle_best = 1e300;
  for (int i = 0; i < angles; ++i) {
    const double a = 2.0 * M_PI * i / angles;
    double val;
    if (value(std::cos(a), std::sin(a), &val) && val < circle_best) {
      circle_best = val;
      best_angle = a;
    }
  }
  const double step = 2.0 * M_PI / angles;
  for (int i = -20000; i <= 20000; ++i) {
    const double a = best_angle + step * i / 10000.0;
    double val;
    if (value(std::cos(a), std::sin(a), &val) && val < circle_best) circle_best = val;
  }
  std::cout << "brute force " << SdpCriterionName(c) << ": disk grid " << best
            << ", circle " << circle_best << "\n";
  return std::min(best, circle_best);
}

TEST(SecondOrderSdp, AgreesWithBruteForceOverTheUnitDisk) {
  std::mt19937_64 rng(11);
  const std::vector<Matrix> h = {RandomNegativeDefinite(3, rng) + RandomSymmetric(3, rng, 0.4),
                                 RandomSymmetric(3, rng, 1.0)};
  for (double eps : {0.0, 0.2}) {
    for (SdpCriterion c : {SdpCriterion::kTraceOpt, SdpCriterion::kMaxEigenvalueOpt}) {
      SdpOptions o;
      o.epsilon = eps;
      auto r = SolveSecondOrderSdp(h, c, o);
      ASSERT_TRUE(r.ok()) << r.status();
      const double brute = BruteForce(h, c, eps);
      std::cout << SdpCriterionName(c) << " eps = " << eps << ": sdp "
                << r->summary.objective << " brute " << brute << " diff "
                << r->summary.objective - brute << "\n";
      EXPECT_NEAR(r->summary.objective, brute, 1e-5);
      EXPECT_LE(r->summary.max_eigenvalue, -eps + 1e-7);
    }
  }
}

TEST(SecondOrderSdp, RotatingTheBasisRotatesTheWeights) {
  std::mt19937_64 rng(23);
  const int m = 6, k = 4;
  std::vector<Matrix> h = {RandomNegativeDefinite(k, rng)};
  for (int i = 1; i < m; ++i) h.push_back(RandomSymmetric(k, rng, 0.7));
  const Matrix q = RandomOrthogonal(m, rng);
  const std::vector<Matrix> rotated = Rotate(h, q);
  for (SdpCriterion c : {SdpCriterion::kTraceOpt, SdpCriterion::kMaxEigenvalueOpt}) {
    auto a = SolveSecondOrderSdp(h, c);
    auto b = SolveSecondOrderSdp(rotated, c);
    ASSERT_TRUE(a.ok()) << a.status();
    ASSERT_TRUE(b.ok()) << b.status();
    const double werr = (b->weights - q.transpose() * a->weights).norm();
    std::cout << SdpCriterionName(c) << " rotation: objectives " << a->summary.objective
              << " " << b->summary.objective << ", ||w' - Q^T w|| = " << werr << "\n";
    EXPECT_NEAR(a->summary.objective, b->summary.objective,
                1e-7 * std::abs(a->summary.objective));
    EXPECT_LT(werr, 1e-4);
  }
}

// H_i = R diag(A_i, 0) R^T: a common null direction r_3 hidden by a rotation.
TEST(SecondOrderSdp, BlockedDirectionsAreProjectedOutSoEpsilonStaysMeaningful) {
  std::mt19937_64 rng(5);
  const Matrix rot = RandomOrthogonal(3, rng);
  std::vector<Matrix> small = {RandomNegativeDefinite(2, rng), RandomSymmetric(2, rng, 0.5),
                               RandomSymmetric(2, rng, 0.5)};
  std::vector<Matrix> h;
  for (const Matrix& a : small) {
    Matrix e = Matrix::Zero(3, 3);
    e.topLeftCorner(2, 2) = a;
    h.push_back(rot * e * rot.transpose());
  }
  SdpOptions o;
  o.epsilon = 0.1;
  o.project_blocked_directions = false;
  auto off = SolveSecondOrderSdp(h, SdpCriterion::kTraceOpt, o);
  std::cout << off.status() << "\n";
  EXPECT_THAT(off.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT(off.status().message(), HasSubstr("epsilon = 0.1"));
  EXPECT_THAT(off.status().message(), HasSubstr("1-dimensional null space"));

  o.project_blocked_directions = true;
  for (SdpCriterion c : {SdpCriterion::kTraceOpt, SdpCriterion::kMaxEigenvalueOpt}) {
    auto on = SolveSecondOrderSdp(h, c, o);
    ASSERT_TRUE(on.ok()) << on.status();
    auto reference = SolveSecondOrderSdp(small, c, o);
    ASSERT_TRUE(reference.ok()) << reference.status();
    std::cout << SdpCriterionName(c) << " projected: objective " << on->summary.objective
              << " (2 x 2 problem " << reference->summary.objective << "), lambda_max "
              << on->summary.max_eigenvalue << ", full " << on->summary.full_max_eigenvalue
              << "\n";
    EXPECT_EQ(on->summary.blocked_dimension, 1);
    EXPECT_TRUE(on->summary.projected);
    EXPECT_EQ(on->summary.lmi_size, 2);
    EXPECT_LE(on->summary.max_eigenvalue, -0.1 + 1e-7);
    EXPECT_NEAR(on->summary.full_max_eigenvalue, 0.0, 1e-12);
    EXPECT_NEAR(on->summary.objective, reference->summary.objective, 1e-7);
    EXPECT_LT((on->weights - reference->weights).norm(), 1e-4);
  }
  // eps = 0 without projection is feasible: the blocked eigenvalue is 0.
  o.epsilon = 0.0;
  o.project_blocked_directions = false;
  auto zero = SolveSecondOrderSdp(h, SdpCriterion::kTraceOpt, o);
  ASSERT_TRUE(zero.ok()) << zero.status();
  EXPECT_EQ(zero->summary.blocked_dimension, 1);
  EXPECT_FALSE(zero->summary.projected);
}

// H_1 = -H_2 = diag(1, -1): H(w) is never NSD unless H(w) = 0.
TEST(SecondOrderSdp, NoNonZeroSemidefiniteHessianIsFailedPrecondition) {
  Matrix a = Matrix::Zero(2, 2);
  a(0, 0) = 1.0;
  a(1, 1) = -1.0;
  auto r = SolveSecondOrderSdp({a, -a}, SdpCriterion::kTraceOpt);
  std::cout << r.status() << "\n";
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT(r.status().message(),
              HasSubstr("no non-zero reward in S has a negative semidefinite Hessian"));
}

// H(w) = [[-w1, w2], [w2, 0]]: NSD only for w2 = 0, where lambda_max = 0, and
// no blocked direction. ME-opt is degenerate; TR-opt picks w = (1, 0).
TEST(SecondOrderSdp, MaxEigenvalueOptReportsDegenerateZeroOptimum) {
  Matrix h1 = Matrix::Zero(2, 2), h2 = Matrix::Zero(2, 2);
  h1(0, 0) = -1.0;
  h2(0, 1) = h2(1, 0) = 1.0;
  auto me = SolveSecondOrderSdp({h1, h2}, SdpCriterion::kMaxEigenvalueOpt);
  std::cout << me.status() << "\n";
  EXPECT_THAT(me.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT(me.status().message(), HasSubstr("use tr-opt"));
  auto tr = SolveSecondOrderSdp({h1, h2}, SdpCriterion::kTraceOpt);
  ASSERT_TRUE(tr.ok()) << tr.status();
  std::cout << "tr-opt on the degenerate case: w = " << tr->weights.transpose() << " "
            << tr->summary.termination << "\n";
  EXPECT_EQ(tr->summary.blocked_dimension, 0);
  EXPECT_NEAR(tr->summary.objective, -1.0, 1e-4);
}

// A random instance of Taxi's shape (m = 99) with k = 60: the first generating
// matrix is negative definite, the others indefinite, and the basis is mixed
// by a random rotation. Compared against tr-heu on the generating basis
// (keeps only the negative definite one) and a better feasible point found by
// bisection between it and the trace minimiser.
TEST(SecondOrderSdp, LargeRandomCaseIsFeasibleAndBeatsHeuristicPoints) {
  std::mt19937_64 rng(99);
  const int m = 99, k = 60;
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Matrix> gen = {RandomNegativeDefinite(k, rng)};
  // Five indefinite ones carry trace (-I + 40 u u^T: trace -20, lambda_max
  // 39), so the trace minimiser -tr/||tr|| is indefinite and the LMI active.
  for (int i = 1; i < m; ++i) {
    Matrix g = RandomSymmetric(k, rng, 0.3);
    if (i <= 5) {
      Vector u(k);
      for (int j = 0; j < k; ++j) u(j) = normal(rng);
      u.normalize();
      g += -Matrix::Identity(k, k) + 40.0 * u * u.transpose();
    }
    gen.push_back(g);
  }
  const Matrix q = RandomOrthogonal(m, rng);
  const std::vector<Matrix> h = Rotate(gen, q);
  Vector tr(m);
  for (int i = 0; i < m; ++i) tr(i) = h[i].trace();
  const Vector heu = q.row(0).transpose();  // = Q^T e_1: gen[0] in the mixed basis
  const Vector d = -tr / tr.norm();
  double lo = 0.0, hi = 1.0;  // largest mix of d keeping H NSD with margin eps
  const double eps = 0.05;
  for (int it = 0; it < 50; ++it) {
    const double mid = 0.5 * (lo + hi);
    const Vector w = ((1.0 - mid) * heu + mid * d).normalized();
    (LambdaMax(Combine(h, w)) <= -eps ? lo : hi) = mid;
  }
  const Vector better = ((1.0 - lo) * heu + lo * d).normalized();
  const double heu_trace = Combine(h, heu).trace(), better_trace = Combine(h, better).trace();
  const double heu_lmax = LambdaMax(Combine(h, heu));
  SdpOptions o;
  o.epsilon = eps;
  for (SdpCriterion c : {SdpCriterion::kTraceOpt, SdpCriterion::kMaxEigenvalueOpt}) {
    auto r = SolveSecondOrderSdp(h, c, o);
    ASSERT_TRUE(r.ok()) << r.status();
    const SdpSummary& s = r->summary;
    std::cout << std::setprecision(10) << SdpCriterionName(c) << " m = 99, k = 60: objective " << s.objective
              << " trace " << s.trace << " lambda_max " << s.max_eigenvalue << " ||w|| "
              << s.weight_norm << " gap " << s.relative_gap << " its " << s.iterations
              << " seconds " << s.seconds << " (" << s.termination << "); tr-heu trace "
              << heu_trace << " lambda_max " << heu_lmax << ", bisection trace "
              << better_trace << " (mix " << lo << ", trace minimiser lambda_max "
              << LambdaMax(Combine(h, d)) << ")\n";
    EXPECT_TRUE(s.feasible);
    EXPECT_LE(s.max_eigenvalue, -eps + 1e-6);
    EXPECT_LE(s.weight_norm, 1.0 + 1e-6);
    if (c == SdpCriterion::kTraceOpt) {
      EXPECT_LE(s.objective, better_trace);
      EXPECT_LE(better_trace, heu_trace);
    } else {
      EXPECT_LE(s.objective, heu_lmax);
    }
  }
}

// Timing only (run with --gtest_also_run_disabled_tests); asserts nothing
// beyond success.
TEST(SecondOrderSdp, DISABLED_ReportSolveTimes) {
  std::mt19937_64 rng(1);
  for (auto [m, k] : {std::pair<int, int>{19, 2}, {99, 60}, {99, 210}}) {
    std::vector<Matrix> gen = {RandomNegativeDefinite(k, rng)};
    for (int i = 1; i < m; ++i) gen.push_back(RandomSymmetric(k, rng, 0.3));
    const std::vector<Matrix> h = Rotate(gen, RandomOrthogonal(m, rng));
    for (SdpCriterion c : {SdpCriterion::kTraceOpt, SdpCriterion::kMaxEigenvalueOpt}) {
      for (double eps : {0.0, 0.05}) {
        SdpOptions o;
        o.epsilon = eps;
        auto r = SolveSecondOrderSdp(h, c, o);
        ASSERT_TRUE(r.ok()) << r.status();
        std::cout << "timing " << SdpCriterionName(c) << " m = " << m << " k = " << k
                  << " eps = " << eps << ": " << r->summary.seconds << " s (setup "
                  << r->summary.setup_seconds << ", solve " << r->summary.solve_seconds << "), "
                  << r->summary.iterations << " its, objective " << r->summary.objective
                  << ", gap " << r->summary.relative_gap << "\n";
      }
    }
  }
}

}  // namespace
}  // namespace crirl
