#include "core/finite/boltzmann_policy.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <tuple>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/random_matrix.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::ExpectInvalid;
using ::crirl::testutil::RandomMatrix;
using ::crirl::testutil::RandomVector;

constexpr int32_t kStates = 7;
constexpr int32_t kFeatures = 4;
constexpr int32_t kActions = 5;
constexpr double kStep = 1e-5;  // central-difference step

std::string Scientific(double x) {
  std::ostringstream out;
  out << std::scientific << x;
  return out.str();
}

BoltzmannPolicy MakePolicy(double eps) {
  auto policy = BoltzmannPolicy::Create(RandomMatrix(kStates, kFeatures, 11), kActions, eps);
  EXPECT_TRUE(policy.ok()) << policy.status();
  return *std::move(policy);
}

// Relative error with a floor of 1 on the denominator (scores of likely
// actions can be tiny).
double RelativeError(const Matrix& expected, const Matrix& actual) {
  return (expected - actual).norm() / std::max(1.0, expected.norm());
}

// d/dtheta LogProb by central differences.
Vector FiniteDifferenceScore(const BoltzmannPolicy& policy, const Vector& theta, int32_t s,
                             int32_t a) {
  Vector g(theta.size());
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    Vector plus = theta, minus = theta;
    plus(i) += kStep;
    minus(i) -= kStep;
    g(i) = (policy.LogProb(plus, s, a) - policy.LogProb(minus, s, a)) / (2 * kStep);
  }
  return g;
}

// d/dtheta Score by central differences (column i = derivative along e_i).
Matrix FiniteDifferenceHessian(const BoltzmannPolicy& policy, const Vector& theta, int32_t s,
                               int32_t a) {
  Matrix h(theta.size(), theta.size());
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    Vector plus = theta, minus = theta;
    plus(i) += kStep;
    minus(i) -= kStep;
    h.col(i) = (policy.Score(plus, s, a) - policy.Score(minus, s, a)) / (2 * kStep);
  }
  return h;
}

// kron(m, zz^T) laid out action-major as in the header.
Matrix KroneckerWithFeatures(const Matrix& m, const Vector& z) {
  const Eigen::Index nf = z.size();
  const Matrix zz = z * z.transpose();
  Matrix out(m.rows() * nf, m.cols() * nf);
  for (Eigen::Index b = 0; b < m.rows(); ++b)
    for (Eigen::Index d = 0; d < m.cols(); ++d) out.block(b * nf, d * nf, nf, nf) = m(b, d) * zz;
  return out;
}

// Calls check(s, a, &relative_error) for every state-action pair, stopping
// at a fatal failure; then records the worst error as the test property
// worst_relative_error.
template <typename Check>
void CheckEveryPairRecordingTheWorst(Check check) {
  double worst = 0.0;
  for (int32_t s = 0; s < kStates; ++s) {
    for (int32_t a = 0; a < kActions; ++a) {
      double err = 0.0;
      check(s, a, &err);
      if (::testing::Test::HasFatalFailure()) return;
      worst = std::max(worst, err);
    }
  }
  ::testing::Test::RecordProperty("worst_relative_error", Scientific(worst));
}

class BoltzmannEpsTest : public ::testing::TestWithParam<double> {};

INSTANTIATE_TEST_SUITE_P(Eps, BoltzmannEpsTest, ::testing::Values(0.0, 0.1, 0.3));

// The analytic derivatives checked against central differences: Score
// against those of LogProb, LogHessian against those of Score.
enum class Derivative { kScore, kLogHessian };

const char* DerivativeName(Derivative d) {
  return d == Derivative::kScore ? "Score" : "LogHessian";
}
void PrintTo(Derivative d, std::ostream* os) { *os << DerivativeName(d); }

class BoltzmannDerivativeTest
    : public ::testing::TestWithParam<std::tuple<double, Derivative>> {};

INSTANTIATE_TEST_SUITE_P(
    EpsAndDerivative, BoltzmannDerivativeTest,
    ::testing::Combine(::testing::Values(0.0, 0.1, 0.3),
                       ::testing::Values(Derivative::kScore, Derivative::kLogHessian)),
    [](const ::testing::TestParamInfo<std::tuple<double, Derivative>>& info) {
      return "Eps0" + std::to_string(static_cast<int>(std::get<0>(info.param) * 10 + 0.5)) +
             DerivativeName(std::get<1>(info.param));
    });

TEST_P(BoltzmannDerivativeTest, MatchesFiniteDifferences) {
  const auto [eps, derivative] = GetParam();
  const bool hessian = derivative == Derivative::kLogHessian;
  const BoltzmannPolicy policy = MakePolicy(eps);
  const Vector theta = RandomVector(policy.num_params(), hessian ? 29 : 23);
  CheckEveryPairRecordingTheWorst([&](int32_t s, int32_t a, double* err) {
    const Matrix expected = hessian ? FiniteDifferenceHessian(policy, theta, s, a)
                                    : Matrix(FiniteDifferenceScore(policy, theta, s, a));
    const Matrix actual =
        hessian ? policy.LogHessian(theta, s, a) : Matrix(policy.Score(theta, s, a));
    ASSERT_EQ(actual.rows(), policy.num_params());
    if (hessian) {
      ASSERT_EQ(actual.cols(), policy.num_params());
      EXPECT_LT((actual - actual.transpose()).norm(), 1e-12);
    } else {
      ASSERT_EQ(actual.cols(), 1);
    }
    *err = RelativeError(expected, actual);
    EXPECT_LT(*err, 1e-6) << "s=" << s << " a=" << a << "\nfinite differences:\n"
                          << expected << "\n" << DerivativeName(derivative) << ":\n" << actual;
  });
}

TEST_P(BoltzmannEpsTest, ActionFactorsGiveScoreAndHessianAsKroneckerProducts) {
  const BoltzmannPolicy policy = MakePolicy(GetParam());
  const Vector theta = RandomVector(policy.num_params(), 31);
  for (int32_t s = 0; s < kStates; ++s) {
    const Vector z = policy.features().row(s).transpose();
    for (int32_t a = 0; a < kActions; ++a) {
      Vector c;
      Matrix m;
      policy.ActionFactors(theta, s, a, &c, &m);
      ASSERT_EQ(c.size(), kActions);
      ASSERT_EQ(m.rows(), kActions);
      ASSERT_EQ(m.cols(), kActions);
      Vector score(policy.num_params());
      for (int32_t b = 0; b < kActions; ++b) score.segment(b * kFeatures, kFeatures) = c(b) * z;
      EXPECT_LT((score - policy.Score(theta, s, a)).norm(), 1e-14);
      EXPECT_LT((KroneckerWithFeatures(m, z) - policy.LogHessian(theta, s, a)).norm(), 1e-13);
      // The sum over the action factor of the score is zero: sum_b c_b =
      // sum_b u_b - sum_b p_b = 1 - 1.
      EXPECT_NEAR(c.sum(), 0.0, 1e-14);
    }
  }
}

// The thesis's (B.5) adds diag(p) - p p^T (the Hessian of log-sum-exp) with a
// plus sign. The correct sign is minus: the plus-sign Hessian disagrees with
// finite differences of the score, LogHessian agrees.
TEST_P(BoltzmannEpsTest, ThesisB5PlusSignDisagreesWithFiniteDifferences) {
  const double eps = GetParam();
  const BoltzmannPolicy policy = MakePolicy(eps);
  const Vector theta = RandomVector(policy.num_params(), 37);
  double smallest_thesis_err = std::numeric_limits<double>::infinity();
  for (int32_t s = 0; s < kStates; ++s) {
    const Vector z = policy.features().row(s).transpose();
    // p = softmax(theta^T zeta_s), computed here independently of the class.
    Eigen::Map<const Matrix> theta_mat(theta.data(), kFeatures, kActions);
    Vector logits = theta_mat.transpose() * z;
    logits.array() -= logits.maxCoeff();
    Vector p = logits.array().exp();
    p /= p.sum();
    const Vector pi = policy.Probabilities(theta, s);
    ASSERT_LT((pi - ((1.0 - eps) * p.array() + eps / kActions).matrix()).norm(), 1e-14);
    for (int32_t a = 0; a < kActions; ++a) {
      // u_b = ((1 - eps) p_a [b == a] + (eps / |A|) p_b) / pi(a|s).
      Vector u = (eps / kActions) * p / pi(a);
      u(a) += (1.0 - eps) * p(a) / pi(a);
      Matrix dp = -p * p.transpose();
      dp.diagonal() += p;
      Matrix du = -u * u.transpose();
      du.diagonal() += u;
      const Matrix thesis_b5 = KroneckerWithFeatures(du + dp, z);
      const Matrix corrected = KroneckerWithFeatures(du - dp, z);
      const Matrix fd = FiniteDifferenceHessian(policy, theta, s, a);
      const double thesis_err = RelativeError(fd, thesis_b5);
      const double corrected_err = RelativeError(fd, corrected);
      const double class_err = RelativeError(fd, policy.LogHessian(theta, s, a));
      smallest_thesis_err = std::min(smallest_thesis_err, thesis_err);
      EXPECT_GT(thesis_err, 1e-2) << "s=" << s << " a=" << a << " eps=" << eps;
      EXPECT_LT(corrected_err, 1e-6) << "s=" << s << " a=" << a << " eps=" << eps;
      EXPECT_LT(class_err, 1e-6) << "s=" << s << " a=" << a << " eps=" << eps;
      if (eps == 0.0) {
        // u = e_a: the first term vanishes and (B.5) is exactly the negation
        // of the true Hessian.
        EXPECT_LT((thesis_b5 + policy.LogHessian(theta, s, a)).norm(), 1e-12);
      }
    }
  }
  RecordProperty("smallest_b5_relative_error", Scientific(smallest_thesis_err));
}

TEST_P(BoltzmannEpsTest, ProbabilitiesAreADistributionBoundedBelowByEpsOverActions) {
  const double eps = GetParam();
  const BoltzmannPolicy policy = MakePolicy(eps);
  // Include a huge theta: the max-subtracted softmax must stay finite.
  for (double scale : {1.0, 50.0, 1e3}) {
    const Vector theta = scale * RandomVector(policy.num_params(), 41);
    const Matrix table = policy.ProbabilityTable(theta);
    ASSERT_EQ(table.rows(), kStates);
    ASSERT_EQ(table.cols(), kActions);
    for (int32_t s = 0; s < kStates; ++s) {
      const Vector p = policy.Probabilities(theta, s);
      ASSERT_EQ(p.size(), kActions);
      ASSERT_TRUE(p.allFinite()) << "scale=" << scale;
      EXPECT_NEAR(p.sum(), 1.0, 1e-12) << "scale=" << scale << " s=" << s;
      EXPECT_GE(p.minCoeff(), eps / kActions - 1e-15) << "scale=" << scale << " s=" << s;
      EXPECT_LE(p.maxCoeff(), 1.0 - eps + eps / kActions + 1e-12);
      EXPECT_LT((table.row(s).transpose() - p).norm(), 1e-14) << "scale=" << scale;
      for (int32_t a = 0; a < kActions; ++a) {
        const double log_prob = policy.LogProb(theta, s, a);
        EXPECT_TRUE(std::isfinite(log_prob)) << "scale=" << scale << " s=" << s << " a=" << a;
        // With eps = 0 and huge logits the probability underflows to 0;
        // LogProb stays finite (log space) and is checked below.
        if (p(a) < 1e-300) continue;
        EXPECT_NEAR(log_prob, std::log(p(a)), 1e-12 * std::max(1.0, std::abs(log_prob)));
      }
    }
  }
}

// eps = 0 with logits in the thousands: pi underflows to 0 for most actions,
// but LogProb is the exact log-softmax and the derivatives stay finite (u = e_a).
TEST(BoltzmannPolicy, HugeLogitsKeepLogProbAndDerivativesFinite) {
  const BoltzmannPolicy policy = MakePolicy(0.0);
  const Vector theta = 1e3 * RandomVector(policy.num_params(), 53);
  Eigen::Map<const Matrix> theta_mat(theta.data(), kFeatures, kActions);
  int32_t underflows = 0;
  for (int32_t s = 0; s < kStates; ++s) {
    const Vector logits = theta_mat.transpose() * policy.features().row(s).transpose();
    const double mx = logits.maxCoeff();
    const double log_sum = mx + std::log((logits.array() - mx).exp().sum());
    const Vector p = policy.Probabilities(theta, s);
    for (int32_t a = 0; a < kActions; ++a) {
      underflows += p(a) == 0.0;
      EXPECT_NEAR(policy.LogProb(theta, s, a), logits(a) - log_sum,
                  1e-12 * std::max(1.0, std::abs(logits(a) - log_sum)))
          << "s=" << s << " a=" << a;
      EXPECT_TRUE(policy.Score(theta, s, a).allFinite()) << "s=" << s << " a=" << a;
      EXPECT_TRUE(policy.LogHessian(theta, s, a).allFinite()) << "s=" << s << " a=" << a;
      // Score factor c = e_a - p.
      Vector c;
      policy.ActionFactors(theta, s, a, &c, nullptr);
      Vector expected = -p;
      expected(a) += 1.0;
      EXPECT_LT((c - expected).norm(), 1e-15) << "s=" << s << " a=" << a;
    }
  }
  EXPECT_GT(underflows, 0);  // the case this test is about really happens
}

// sum_a pi(a|s) grad log pi(a|s) = grad sum_a pi(a|s) = 0, the identity
// behind Prop. 4.1 (fully visited states lose one rank).
TEST_P(BoltzmannEpsTest, PolicyWeightedScoresSumToZero) {
  const BoltzmannPolicy policy = MakePolicy(GetParam());
  const Vector theta = RandomVector(policy.num_params(), 43);
  for (int32_t s = 0; s < kStates; ++s) {
    const Vector p = policy.Probabilities(theta, s);
    Vector sum = Vector::Zero(policy.num_params());
    double scale = 0.0;
    for (int32_t a = 0; a < kActions; ++a) {
      sum += p(a) * policy.Score(theta, s, a);
      scale += p(a) * policy.Score(theta, s, a).norm();
    }
    EXPECT_LT(sum.norm(), 1e-14 * std::max(1.0, scale)) << "s=" << s;
  }
}

// The information identity: sum_a pi (Hess log pi + score score^T) =
// Hess sum_a pi = 0.
TEST_P(BoltzmannEpsTest, ExpectedHessianIsMinusFisherInformation) {
  const BoltzmannPolicy policy = MakePolicy(GetParam());
  const Vector theta = RandomVector(policy.num_params(), 47);
  for (int32_t s = 0; s < kStates; ++s) {
    const Vector p = policy.Probabilities(theta, s);
    Matrix sum = Matrix::Zero(policy.num_params(), policy.num_params());
    Matrix fisher = Matrix::Zero(policy.num_params(), policy.num_params());
    for (int32_t a = 0; a < kActions; ++a) {
      const Vector g = policy.Score(theta, s, a);
      sum += p(a) * (policy.LogHessian(theta, s, a) + g * g.transpose());
      fisher += p(a) * g * g.transpose();
    }
    EXPECT_LT(sum.norm(), 1e-12 * std::max(1.0, fisher.norm())) << "s=" << s;
  }
}

TEST(BoltzmannPolicy, CreateReportsSizes) {
  auto policy = BoltzmannPolicy::Create(RandomMatrix(kStates, kFeatures, 3), kActions, 0.2);
  ASSERT_TRUE(policy.ok()) << policy.status();
  EXPECT_EQ(policy->num_states(), kStates);
  EXPECT_EQ(policy->num_features(), kFeatures);
  EXPECT_EQ(policy->num_actions(), kActions);
  EXPECT_EQ(policy->num_params(), kActions * kFeatures);
  EXPECT_DOUBLE_EQ(policy->eps(), 0.2);
}

TEST(BoltzmannPolicy, CreateTabularHasOneHotFeaturesAndStatesTimesActionsParams) {
  auto policy = BoltzmannPolicy::CreateTabular(6, 3, 0.0);
  ASSERT_TRUE(policy.ok()) << policy.status();
  EXPECT_EQ(policy->num_states(), 6);
  EXPECT_EQ(policy->num_features(), 6);
  EXPECT_EQ(policy->num_params(), 6 * 3);
  EXPECT_EQ(policy->features(), Matrix::Identity(6, 6));
  // theta[a * 6 + s] is the logit of a in s.
  Vector theta = Vector::Zero(18);
  theta(2 * 6 + 4) = std::log(2.0);  // state 4, action 2: odds 2:1:1
  const Vector p = policy->Probabilities(theta, 4);
  EXPECT_NEAR(p(0), 0.25, 1e-15);
  EXPECT_NEAR(p(1), 0.25, 1e-15);
  EXPECT_NEAR(p(2), 0.5, 1e-15);
  EXPECT_NEAR(policy->Probabilities(theta, 3)(2), 1.0 / 3.0, 1e-15);
}

TEST(BoltzmannPolicy, CreateRejectsEpsOutsideUnitInterval) {
  for (double eps : {1.0, -0.1, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    SCOPED_TRACE(::testing::Message() << "eps=" << eps);
    ExpectInvalid(BoltzmannPolicy::Create(RandomMatrix(3, 2, 5), 2, eps), "eps");
  }
  ExpectInvalid(BoltzmannPolicy::CreateTabular(3, 2, 1.0), "eps");
}

TEST(BoltzmannPolicy, CreateRejectsNonFiniteFeatures) {
  for (double bad : {std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity()}) {
    Matrix features = RandomMatrix(3, 2, 7);
    features(1, 1) = bad;
    ExpectInvalid(BoltzmannPolicy::Create(features, 2, 0.0), "state_features");
  }
}

TEST(BoltzmannPolicy, CreateRejectsEmptyFeatures) {
  for (const Matrix& features : {Matrix(0, 3), Matrix(3, 0)}) {
    ExpectInvalid(BoltzmannPolicy::Create(features, 2, 0.0), "state_features");
  }
}

TEST(BoltzmannPolicy, CreateRejectsNonPositiveSizes) {
  ExpectInvalid(BoltzmannPolicy::Create(RandomMatrix(3, 2, 9), 0, 0.0), "num_actions");
  ExpectInvalid(BoltzmannPolicy::CreateTabular(0, 2, 0.0), "num_states");
}

}  // namespace
}  // namespace crirl
