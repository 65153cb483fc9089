#include "core/continuous/knn_reward.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <iostream>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/random_matrix.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::ExpectInvalid;
using ::crirl::testutil::RandomMatrix;
using ::crirl::testutil::RandomVector;
using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

Matrix Column(std::initializer_list<double> values) {
  Matrix m(values.size(), 1);
  Eigen::Index i = 0;
  for (double v : values) m(i++, 0) = v;
  return m;
}

Vector Values(std::initializer_list<double> values) { return Column(values).col(0); }

KnnRewardModel MakeModel(const Matrix& states, const Matrix& actions, const Vector& rewards,
                         const KnnRewardOptions& options) {
  auto model = KnnRewardModel::Create(states, actions, rewards, options);
  EXPECT_TRUE(model.ok()) << model.status();
  return *std::move(model);
}

Vector EvaluateOrDie(const KnnRewardModel& model, const Matrix& states, const Matrix& actions) {
  auto r = model.Evaluate(states, actions);
  EXPECT_TRUE(r.ok()) << r.status();
  auto brute = model.EvaluateBruteForce(states, actions);
  EXPECT_TRUE(brute.ok()) << brute.status();
  EXPECT_EQ(*r, *brute);
  return *r;
}

// The tiny example: 1-D states {0, 1, 3}, actions all 0, rewards {1, 2, 4}.
struct Tiny {
  Matrix states = Column({0.0, 1.0, 3.0});
  Matrix actions = Column({0.0, 0.0, 0.0});
  Vector rewards = Values({1.0, 2.0, 4.0});
  // Queries (0.4, 0) and (2.5, 1).
  Matrix query_states = Column({0.4, 2.5});
  Matrix query_actions = Column({0.0, 1.0});
};

KnnRewardOptions UnitOptions() {
  KnnRewardOptions o;
  o.num_neighbors = 2;
  o.state_bandwidth = 1.0;
  o.action_bandwidth = 1.0;
  return o;
}

TEST(KnnRewardModelTest, DefaultsAreTheThesisValues) {
  const KnnRewardOptions o;
  EXPECT_EQ(o.num_neighbors, 2);
  EXPECT_EQ(o.state_bandwidth, 4.0);
  EXPECT_EQ(o.action_bandwidth, 4.0);
  EXPECT_FALSE(o.penalty.enabled);
  EXPECT_EQ(o.penalty.alpha, 0.5);
  EXPECT_EQ(o.penalty.bandwidth, 4.0);
  EXPECT_EQ(o.penalty.num_neighbors, 5);
  EXPECT_TRUE(o.Validate().ok());
}

TEST(KnnRewardModelTest, TinyExampleMatchesHandComputation) {
  const Tiny t;
  const KnnRewardModel model = MakeModel(t.states, t.actions, t.rewards, UnitOptions());
  const Vector r = EvaluateOrDie(model, t.query_states, t.query_actions);
  // (0.4, 0): squared distances 0.16, 0.36, 6.76 -> neighbours 0 and 1.
  const double w0 = std::exp(-0.08), w1 = std::exp(-0.18);
  EXPECT_NEAR(r(0), (1.0 * w0 + 2.0 * w1) / (w0 + w1), 1e-15);
  // (2.5, 1): squared distances 7.25, 3.25, 1.25 -> neighbours 2 and 1.
  const double v2 = std::exp(-0.625), v1 = std::exp(-1.625);
  EXPECT_NEAR(r(1), (4.0 * v2 + 2.0 * v1) / (v2 + v1), 1e-15);
  // At a support pair, the kNN formula is applied too (documented choice).
  const Vector at_support = EvaluateOrDie(model, Column({3.0}), Column({0.0}));
  const double u2 = 1.0, u1 = std::exp(-2.0);
  EXPECT_NEAR(at_support(0), (4.0 * u2 + 2.0 * u1) / (u2 + u1), 1e-15);
}

TEST(KnnRewardModelTest, BandwidthsScaleStateAndActionSeparately) {
  const Tiny t;
  KnnRewardOptions o = UnitOptions();
  o.state_bandwidth = 2.0;
  o.action_bandwidth = 0.5;
  const KnnRewardModel model = MakeModel(t.states, t.actions, t.rewards, o);
  const Vector r = EvaluateOrDie(model, Column({2.5}), Column({1.0}));
  // Exponents 1/2 (ds^2 / 4 + da^2 / 0.25): 2.78125, 2.28125, 2.03125.
  const double w2 = std::exp(-0.5 * (0.0625 + 4.0)), w1 = std::exp(-0.5 * (0.5625 + 4.0));
  EXPECT_NEAR(r(0), (4.0 * w2 + 2.0 * w1) / (w2 + w1), 1e-15);
}

TEST(KnnRewardModelTest, NeighboursAreNearestInTheScaledSpace) {
  // Raw Euclidean nearest of (3, 1.5) is (5, 0) (d^2 = 6.25 vs 9.25), but
  // with sigma_S = 10, sigma_A = 1 the kernel weight of (0, 2) is larger
  // (exponent 0.17 vs 1.145): the scaled search picks it (a documented
  // deviation from the thesis's raw-distance KNN).
  Matrix states = Column({0.0, 5.0, 0.0});
  Matrix actions = Column({0.0, 0.0, 2.0});
  KnnRewardOptions o;
  o.num_neighbors = 1;
  o.state_bandwidth = 10.0;
  o.action_bandwidth = 1.0;
  const KnnRewardModel model = MakeModel(states, actions, Values({10.0, 20.0, 30.0}), o);
  EXPECT_EQ(EvaluateOrDie(model, Column({3.0}), Column({1.5}))(0), 30.0);
}

TEST(KnnRewardModelTest, PenalisedTinyExampleMatchesHandComputation) {
  const Tiny t;
  KnnRewardOptions o = UnitOptions();
  o.penalty.enabled = true;
  o.penalty.alpha = 0.5;
  o.penalty.bandwidth = 1.0;
  o.penalty.num_neighbors = 2;
  const KnnRewardModel model = MakeModel(t.states, t.actions, t.rewards, o);
  // P at the support pairs: 1 + e^-0.5, 1 + e^-0.5, 1 + e^-2.
  const double p_max = 1.0 + std::exp(-0.5);
  EXPECT_NEAR(model.penalty_normalizer(), p_max, 1e-15);
  EXPECT_EQ(model.reward_min(), 1.0);
  EXPECT_EQ(model.reward_max(), 4.0);
  const Vector r = EvaluateOrDie(model, t.query_states, t.query_actions);
  const double w0 = std::exp(-0.08), w1 = std::exp(-0.18);
  const double r_hat0 = (1.0 * w0 + 2.0 * w1) / (w0 + w1);
  // P(0.4, 0) = e^-0.08 + e^-0.18 = 1.758 > P_max: pbar is clamped to 1.
  ASSERT_GT((w0 + w1) / p_max, 1.0);
  EXPECT_NEAR(r(0), 0.5 * (r_hat0 - 1.0) / 3.0 + 0.5 * 1.0, 1e-15);
  const double v2 = std::exp(-0.625), v1 = std::exp(-1.625);
  const double r_hat1 = (4.0 * v2 + 2.0 * v1) / (v2 + v1);
  EXPECT_NEAR(r(1), 0.5 * (r_hat1 - 1.0) / 3.0 + 0.5 * (v2 + v1) / p_max, 1e-15);
}

TEST(KnnRewardModelTest, PenalisedRewardLiesInUnitInterval) {
  const Matrix states = RandomMatrix(400, 2, 1, 3.0);
  const Matrix actions = RandomMatrix(400, 1, 2, 3.0);
  const Vector rewards = RandomMatrix(400, 1, 3, 10.0).col(0);
  for (double alpha : {0.0, 0.3, 1.0}) {
    KnnRewardOptions o;
    o.penalty.enabled = true;
    o.penalty.alpha = alpha;
    const KnnRewardModel model = MakeModel(states, actions, rewards, o);
    // Queries near, inside and far from the data, and the support itself.
    Matrix qs(1400, 2), qa(1400, 1);
    qs << RandomMatrix(1000, 2, 4, 6.0), RandomMatrix(400, 2, 5, 100.0);
    qa << RandomMatrix(1000, 1, 6, 6.0), RandomMatrix(400, 1, 7, 100.0);
    for (const auto& [s, a] : {std::pair<Matrix, Matrix>{qs, qa}, {states, actions}}) {
      const Vector r = EvaluateOrDie(model, s, a);
      EXPECT_GE(r.minCoeff(), 0.0) << "alpha " << alpha;
      EXPECT_LE(r.maxCoeff(), 1.0) << "alpha " << alpha;
    }
  }
}

TEST(KnnRewardModelTest, FarQueriesTendToAlphaTimesScaledReward) {
  const Matrix states = RandomMatrix(300, 2, 11);
  const Matrix actions = RandomMatrix(300, 2, 12);
  const Vector rewards = RandomMatrix(300, 1, 13).col(0);
  KnnRewardOptions plain;
  KnnRewardOptions penalised;
  penalised.penalty.enabled = true;
  penalised.penalty.alpha = 0.7;
  const KnnRewardModel plain_model = MakeModel(states, actions, rewards, plain);
  const KnnRewardModel model = MakeModel(states, actions, rewards, penalised);
  const double range = rewards.maxCoeff() - rewards.minCoeff();
  // Moving away along a ray: pbar decays like exp(-d^2 / (2 sigma_p^2)).
  double previous_gap = std::numeric_limits<double>::infinity();
  for (double distance : {5.0, 20.0, 60.0, 1e3, 1e6}) {
    Matrix qs = Matrix::Constant(1, 2, distance), qa = Matrix::Constant(1, 2, -distance);
    const double r_hat = EvaluateOrDie(plain_model, qs, qa)(0);
    EXPECT_TRUE(std::isfinite(r_hat));  // no 0/0 far from the data
    EXPECT_GE(r_hat, rewards.minCoeff());
    EXPECT_LE(r_hat, rewards.maxCoeff());
    const double r = EvaluateOrDie(model, qs, qa)(0);
    const double alpha_r_bar = 0.7 * (r_hat - rewards.minCoeff()) / range;
    const double gap = r - alpha_r_bar;  // (1 - alpha) pbar
    EXPECT_GE(gap, -1e-15);
    EXPECT_LE(gap, previous_gap + 1e-15);
    previous_gap = gap;
    if (distance >= 60.0) {
      EXPECT_NEAR(r, alpha_r_bar, 1e-15) << distance;
    }
  }
}

TEST(KnnRewardModelTest, ConstantRewardsGiveZeroScaledReward) {
  KnnRewardOptions o = UnitOptions();
  o.penalty.enabled = true;
  o.penalty.alpha = 0.25;
  o.penalty.num_neighbors = 1;
  const KnnRewardModel model =
      MakeModel(Column({0.0, 10.0}), Column({0.0, 0.0}), Values({3.0, 3.0}), o);
  EXPECT_EQ(model.penalty_normalizer(), 1.0);
  const Vector plain = EvaluateOrDie(
      MakeModel(Column({0.0, 10.0}), Column({0.0, 0.0}), Values({3.0, 3.0}), UnitOptions()),
      Column({1.0}), Column({0.0}));
  EXPECT_EQ(plain(0), 3.0);
  // Rbar = 0, pbar = exp(-1/2 * 1^2 / 4^2).
  EXPECT_NEAR(EvaluateOrDie(model, Column({1.0}), Column({0.0}))(0), 0.75 * std::exp(-0.5 / 16.0),
              1e-15);
}

TEST(KnnRewardModelTest, MoreNeighboursThanSupportUsesAll) {
  KnnRewardOptions o;
  o.num_neighbors = 10;
  o.penalty.enabled = true;
  const KnnRewardModel single =
      MakeModel(Matrix::Constant(1, 2, 1.0), Matrix::Constant(1, 1, 0.0), Values({-2.0}), o);
  const Vector r = EvaluateOrDie(single, RandomMatrix(5, 2, 1), RandomMatrix(5, 1, 2));
  // One support value: Rhat = -2 and Rbar = 0, pbar = exp(...) <= 1.
  EXPECT_LE(r.maxCoeff(), 0.5);
  KnnRewardOptions plain;
  plain.num_neighbors = 10;
  const KnnRewardModel three =
      MakeModel(Column({0.0, 1.0, 2.0}), Column({0.0, 0.0, 0.0}), Values({1.0, 2.0, 3.0}), plain);
  const Vector r3 = EvaluateOrDie(three, Column({1.0}), Column({0.0}));
  EXPECT_NEAR(r3(0), 2.0, 1e-15);  // symmetric weights around the middle
}

TEST(KnnRewardModelTest, DuplicateSupportPairsAreAveraged) {
  Matrix states = Matrix::Constant(50, 2, 1.0);
  Matrix actions = Matrix::Constant(50, 1, -1.0);
  Vector rewards = Vector::LinSpaced(50, 0.0, 49.0);
  KnnRewardOptions o;
  o.num_neighbors = 50;
  o.penalty.enabled = true;
  o.penalty.num_neighbors = 5;
  const KnnRewardModel model = MakeModel(states, actions, rewards, o);
  EXPECT_NEAR(model.penalty_normalizer(), 5.0, 1e-15);
  const Vector r = EvaluateOrDie(model, Matrix::Constant(1, 2, 1.0), Matrix::Constant(1, 1, -1.0));
  EXPECT_NEAR(r(0), 0.5 * 0.5 + 0.5 * 1.0, 1e-14);
}

// P_max by sorting all distances, independent of the model's code paths.
double ReferenceNormalizer(const Matrix& states, const Matrix& actions, double sigma, int k) {
  const int64_t n = states.rows();
  double best = 0.0;
  for (int64_t i = 0; i < n; ++i) {
    std::vector<double> d2(n);
    for (int64_t j = 0; j < n; ++j)
      d2[j] = ((states.row(i) - states.row(j)).squaredNorm() +
               (actions.row(i) - actions.row(j)).squaredNorm()) /
              (sigma * sigma);
    std::sort(d2.begin(), d2.end());
    double p = 0.0;
    for (int j = 0; j < std::min<int64_t>(k, n); ++j) p += std::exp(-0.5 * d2[j]);
    best = std::max(best, p);
  }
  return best;
}

TEST(KnnRewardModelTest, PenaltyNormalizerMatchesReference) {
  const Matrix states = RandomMatrix(200, 2, 21);
  const Matrix actions = RandomMatrix(200, 1, 22);
  const Vector rewards = RandomMatrix(200, 1, 23).col(0);
  for (double action_bandwidth : {4.0, 0.7}) {  // shared and separate penalty trees
    KnnRewardOptions o;
    o.action_bandwidth = action_bandwidth;
    o.penalty.enabled = true;
    o.penalty.bandwidth = 0.5;
    const KnnRewardModel model = MakeModel(states, actions, rewards, o);
    EXPECT_NEAR(model.penalty_normalizer(), ReferenceNormalizer(states, actions, 0.5, 5), 1e-12)
        << action_bandwidth;
    EXPECT_GE(model.penalty_normalizer(), 1.0);
  }
}

struct RandomCase {
  int32_t state_dim;
  int32_t action_dim;
  int32_t k;
  double state_bandwidth;
  double action_bandwidth;
  bool penalty;
  int32_t k_p;
};

class KdTreeVsBruteForceTest : public ::testing::TestWithParam<RandomCase> {};

TEST_P(KdTreeVsBruteForceTest, AgreeOnRandomData) {
  const RandomCase c = GetParam();
  constexpr int64_t kSupport = 3000, kQueries = 700;
  const Matrix states = RandomMatrix(kSupport, c.state_dim, 31, 2.0);
  const Matrix actions = RandomMatrix(kSupport, c.action_dim, 32, 2.0);
  const Vector rewards = RandomMatrix(kSupport, 1, 33).col(0);
  KnnRewardOptions o;
  o.num_neighbors = c.k;
  o.state_bandwidth = c.state_bandwidth;
  o.action_bandwidth = c.action_bandwidth;
  o.penalty.enabled = c.penalty;
  o.penalty.alpha = 0.4;
  o.penalty.bandwidth = 1.5;
  o.penalty.num_neighbors = c.k_p;
  const KnnRewardModel model = MakeModel(states, actions, rewards, o);
  // Queries from the data's region and beyond, plus the support itself.
  Matrix qs(kQueries + 100, c.state_dim), qa(kQueries + 100, c.action_dim);
  qs << RandomMatrix(kQueries, c.state_dim, 34, 3.0), states.topRows(100);
  qa << RandomMatrix(kQueries, c.action_dim, 35, 3.0), actions.topRows(100);
  auto tree = model.Evaluate(qs, qa);
  auto brute = model.EvaluateBruteForce(qs, qa);
  ASSERT_TRUE(tree.ok()) << tree.status();
  ASSERT_TRUE(brute.ok()) << brute.status();
  ASSERT_EQ(tree->size(), kQueries + 100);
  EXPECT_LE((*tree - *brute).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(tree->allFinite());

  // A batch of 3000 is searched in Z-order; batches under 1024 in row order:
  // the same values, bit for bit. EvaluateSupport is Evaluate at the
  // support, bit for bit, with the penalty densities Create computed.
  auto whole = model.Evaluate(states, actions);
  ASSERT_TRUE(whole.ok()) << whole.status();
  Vector pieces(kSupport);
  for (int64_t start = 0; start < kSupport; start += 500) {
    const int64_t len = std::min<int64_t>(500, kSupport - start);
    auto part = model.Evaluate(states.middleRows(start, len), actions.middleRows(start, len));
    ASSERT_TRUE(part.ok()) << part.status();
    pieces.segment(start, len) = *part;
  }
  EXPECT_EQ(*whole, pieces);
  EXPECT_EQ(model.EvaluateSupport(), *whole);
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, KdTreeVsBruteForceTest,
    ::testing::Values(RandomCase{1, 1, 2, 4.0, 4.0, false, 5},
                      RandomCase{2, 1, 2, 4.0, 4.0, true, 5},
                      RandomCase{2, 2, 5, 0.5, 0.5, true, 3},
                      RandomCase{2, 1, 3, 0.3, 1.2, true, 5},  // separate penalty tree
                      RandomCase{3, 2, 1, 1.0, 2.0, false, 5},
                      RandomCase{5, 4, 4, 1.0, 0.5, true, 6}),  // dim 9: dynamic-size tree
    [](const ::testing::TestParamInfo<RandomCase>& info) {
      const RandomCase& c = info.param;
      return absl::StrCat("S", c.state_dim, "A", c.action_dim, "K", c.k,
                          c.penalty ? "Penalised" : "Plain", info.index);
    });

TEST(KnnRewardModelTest, KdTreeIsMuchFasterThanBruteForce) {
  constexpr int64_t kSupport = 10000, kQueries = 2000;
  const Matrix states = RandomMatrix(kSupport, 2, 41, 2.0);
  const Matrix actions = RandomMatrix(kSupport, 1, 42, 2.0);
  const Vector rewards = RandomMatrix(kSupport, 1, 43).col(0);
  KnnRewardOptions o;
  o.state_bandwidth = 0.5;
  o.action_bandwidth = 0.5;
  o.penalty.enabled = true;
  o.penalty.bandwidth = 0.5;
  const KnnRewardModel model = MakeModel(states, actions, rewards, o);
  const Matrix qs = RandomMatrix(kQueries, 2, 44, 2.0), qa = RandomMatrix(kQueries, 1, 45, 2.0);
  // Process CPU time (std::clock), best of 3 for each: less sensitive than
  // wall time to other jobs on a shared machine.
  auto cpu_seconds = [] { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; };
  double tree_seconds = std::numeric_limits<double>::infinity();
  double brute_seconds = std::numeric_limits<double>::infinity();
  Vector tree, brute;
  for (int rep = 0; rep < 3; ++rep) {
    const double t0 = cpu_seconds();
    tree = *model.Evaluate(qs, qa);
    const double t1 = cpu_seconds();
    brute = *model.EvaluateBruteForce(qs, qa);
    const double t2 = cpu_seconds();
    tree_seconds = std::min(tree_seconds, t1 - t0);
    brute_seconds = std::min(brute_seconds, t2 - t1);
  }
  EXPECT_LE((tree - brute).cwiseAbs().maxCoeff(), 1e-12);
  const double ratio = brute_seconds / std::max(tree_seconds, 1e-6);
  std::cout << "kd-tree " << tree_seconds * 1e3 << " ms, brute force " << brute_seconds * 1e3
            << " ms CPU for " << kQueries << " queries on " << kSupport << " support pairs: ratio "
            << ratio << "\n";
  RecordProperty("speedup", std::to_string(ratio));
  // O(log n) vs O(n) per query: the measured ratio is ~20-50x here; 5x
  // leaves plenty of room for noise.
  EXPECT_GT(ratio, 5.0);
}

TEST(KnnRewardModelTest, CopiesAndRebuildsFromFieldsEvaluateIdentically) {
  const Matrix states = RandomMatrix(500, 2, 51);
  const Matrix actions = RandomMatrix(500, 1, 52);
  const Vector rewards = RandomMatrix(500, 1, 53).col(0);
  KnnRewardOptions o;
  o.num_neighbors = 3;
  o.state_bandwidth = 0.8;
  o.action_bandwidth = 1.1;
  o.penalty.enabled = true;
  o.penalty.alpha = 0.6;
  o.penalty.bandwidth = 0.9;
  o.penalty.num_neighbors = 4;
  const KnnRewardModel model = MakeModel(states, actions, rewards, o);
  const KnnRewardModel copy = model;  // shares the immutable tree
  const KnnRewardModel rebuilt =
      MakeModel(model.support_states(), model.support_actions(), model.rewards(), model.options());
  EXPECT_EQ(rebuilt.penalty_normalizer(), model.penalty_normalizer());
  EXPECT_EQ(model.num_support(), 500);
  EXPECT_EQ(model.state_dim(), 2);
  EXPECT_EQ(model.action_dim(), 1);
  EXPECT_EQ(model.support_states(), states);
  EXPECT_EQ(model.support_actions(), actions);
  EXPECT_EQ(model.rewards(), rewards);
  EXPECT_EQ(model.options().penalty.num_neighbors, 4);
  const Matrix qs = RandomMatrix(300, 2, 54), qa = RandomMatrix(300, 1, 55);
  const Vector expected = EvaluateOrDie(model, qs, qa);
  EXPECT_EQ(EvaluateOrDie(copy, qs, qa), expected);
  EXPECT_EQ(EvaluateOrDie(rebuilt, qs, qa), expected);
  // An empty batch.
  auto empty = model.Evaluate(Matrix(0, 2), Matrix(0, 1));
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty->size(), 0);
}

// ---------------------------------------------------------------------------
// Errors

TEST(KnnRewardModelErrorsTest, CreateRejectsBadSupport) {
  const Matrix s = RandomMatrix(4, 2, 1), a = RandomMatrix(4, 1, 2);
  const Vector r = RandomMatrix(4, 1, 3).col(0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(KnnRewardModel::Create(Matrix(0, 2), Matrix(0, 1), Vector(0)).status(),
                "support_states");
  ExpectInvalid(KnnRewardModel::Create(Matrix(4, 0), a, r).status(), "support_states");
  ExpectInvalid(KnnRewardModel::Create(s, RandomMatrix(3, 1, 2), r).status(), "support_actions");
  ExpectInvalid(KnnRewardModel::Create(s, Matrix(4, 0), r).status(), "support_actions");
  ExpectInvalid(KnnRewardModel::Create(s, a, Vector::Zero(5)).status(), "rewards");
  Matrix bad_s = s;
  bad_s(2, 1) = nan;
  ExpectInvalid(KnnRewardModel::Create(bad_s, a, r).status(), "support_states");
  Matrix bad_a = a;
  bad_a(0, 0) = std::numeric_limits<double>::infinity();
  ExpectInvalid(KnnRewardModel::Create(s, bad_a, r).status(), "support_actions");
  Vector bad_r = r;
  bad_r(3) = nan;
  ExpectInvalid(KnnRewardModel::Create(s, a, bad_r).status(), "rewards");
}

TEST(KnnRewardModelErrorsTest, CreateRejectsBadOptions) {
  const Matrix s = RandomMatrix(4, 2, 1), a = RandomMatrix(4, 1, 2);
  const Vector r = RandomMatrix(4, 1, 3).col(0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto expect = [&](const KnnRewardOptions& o, const std::string& field) {
    ExpectInvalid(o.Validate(), field);
    ExpectInvalid(KnnRewardModel::Create(s, a, r, o).status(), field);
  };
  KnnRewardOptions o;
  o.num_neighbors = 0;
  expect(o, "num_neighbors");
  o = {};
  o.state_bandwidth = 0.0;
  expect(o, "state_bandwidth");
  o = {};
  o.action_bandwidth = nan;
  expect(o, "action_bandwidth");
  o = {};
  o.action_bandwidth = -1.0;
  expect(o, "action_bandwidth");
  o = {};
  o.penalty.alpha = 1.5;
  expect(o, "penalty.alpha");
  o = {};
  o.penalty.alpha = nan;
  expect(o, "penalty.alpha");
  o = {};
  o.penalty.bandwidth = 0.0;
  expect(o, "penalty.bandwidth");
  o = {};
  o.penalty.num_neighbors = 0;
  expect(o, "penalty.num_neighbors");
}

TEST(KnnRewardModelErrorsTest, EvaluateRejectsBadQueries) {
  const KnnRewardModel model =
      MakeModel(RandomMatrix(10, 2, 1), RandomMatrix(10, 1, 2), RandomMatrix(10, 1, 3).col(0), {});
  for (bool brute : {false, true}) {
    auto eval = [&](const Matrix& s, const Matrix& a) {
      return brute ? model.EvaluateBruteForce(s, a).status() : model.Evaluate(s, a).status();
    };
    ExpectInvalid(eval(RandomMatrix(3, 3, 4), RandomMatrix(3, 1, 5)), "states");
    ExpectInvalid(eval(RandomMatrix(3, 2, 4), RandomMatrix(3, 2, 5)), "actions");
    ExpectInvalid(eval(RandomMatrix(3, 2, 4), RandomMatrix(2, 1, 5)), "actions");
    Matrix nan_states = RandomMatrix(3, 2, 4);
    nan_states(1, 0) = std::numeric_limits<double>::quiet_NaN();
    ExpectInvalid(eval(nan_states, RandomMatrix(3, 1, 5)), "states");
    Matrix nan_actions = RandomMatrix(3, 1, 5);
    nan_actions(2, 0) = std::numeric_limits<double>::quiet_NaN();
    ExpectInvalid(eval(RandomMatrix(3, 2, 4), nan_actions), "actions");
  }
}

}  // namespace
}  // namespace crirl
