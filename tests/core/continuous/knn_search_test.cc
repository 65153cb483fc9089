// AllNearestNeighbours (core/continuous/knn_search.h): the sorted window (1D) and the
// kd-tree return the same neighbour lists and distances, bit for bit, as an
// exhaustive search ordered by (squared distance, index), on random data
// with many ties (duplicated values, as 1D LQG's common initial state, and
// values on a coarse grid, whose distances tie on both sides).
#include "core/continuous/knn_search.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

struct Lists {
  std::vector<uint32_t> idx;
  std::vector<double> d2;
};

// Exhaustive: every point's distances, sorted by (d2, index), the first k.
Lists BruteForce(const std::vector<double>& points, size_t dim, size_t k) {
  const size_t n = points.size() / dim;
  Lists out{std::vector<uint32_t>(n * k), std::vector<double>(n * k)};
  std::vector<uint32_t> idx(n);
  std::vector<double> d2(n);
  for (size_t j = 0; j < n; ++j) {
    for (size_t i = 0; i < n; ++i) {
      double sum = 0.0;
      for (size_t d = 0; d < dim; ++d) {
        const double diff = points[j * dim + d] - points[i * dim + d];
        sum += diff * diff;
      }
      idx[i] = static_cast<uint32_t>(i);
      d2[i] = sum;
    }
    SortByDistanceThenIndex(n, idx.data(), d2.data());
    for (size_t q = 0; q < k; ++q) {
      out.idx[j * k + q] = idx[q];
      out.d2[j * k + q] = d2[q];
    }
  }
  return out;
}

Lists Search(const std::vector<double>& points, size_t dim, size_t k, AllNeighboursMethod method) {
  const size_t n = points.size() / dim;
  Lists out{std::vector<uint32_t>(n * k), std::vector<double>(n * k)};
  const absl::Status st =
      AllNearestNeighbours(points, dim, k, method, out.idx.data(), out.d2.data());
  EXPECT_TRUE(st.ok()) << st;
  return out;
}

// n points: a quarter at one value (a common start state), a quarter on a
// grid of step 0.25 (ties left and right of a query), the rest continuous.
std::vector<double> TiedPoints(size_t n, size_t dim, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_int_distribution<int> grid(-8, 8);
  std::vector<double> points(n * dim);
  for (size_t i = 0; i < n; ++i) {
    const int kind = static_cast<int>(i % 4);
    for (size_t d = 0; d < dim; ++d) {
      double& x = points[i * dim + d];
      x = kind == 0 ? -4.0 : kind == 1 ? 0.25 * grid(rng) : normal(rng);
    }
  }
  return points;
}

class AllNeighboursTest : public ::testing::TestWithParam<size_t> {};

TEST_P(AllNeighboursTest, WindowAndKdTreeMatchBruteForceBitForBitIn1DWithTies) {
  const size_t k = GetParam();
  const std::vector<double> points = TiedPoints(1200, 1, 7);
  const Lists expected = BruteForce(points, 1, k);
  for (AllNeighboursMethod method : {AllNeighboursMethod::kSortedWindow,
                                     AllNeighboursMethod::kKdTree, AllNeighboursMethod::kAuto}) {
    SCOPED_TRACE(static_cast<int>(method));
    const Lists got = Search(points, 1, k, method);
    EXPECT_EQ(got.idx, expected.idx);
    EXPECT_EQ(got.d2, expected.d2);
  }
}

TEST_P(AllNeighboursTest, KdTreeMatchesBruteForceBitForBitIn2DWithTies) {
  const size_t k = GetParam();
  const std::vector<double> points = TiedPoints(800, 2, 8);
  const Lists expected = BruteForce(points, 2, k);
  const Lists got = Search(points, 2, k, AllNeighboursMethod::kAuto);
  EXPECT_EQ(got.idx, expected.idx);
  EXPECT_EQ(got.d2, expected.d2);
}

INSTANTIATE_TEST_SUITE_P(Neighbours, AllNeighboursTest, ::testing::Values(1, 2, 10, 37));

TEST(ZOrder, InterleavesTheCoordinateBitsLowestDimensionFirst) {
  // (1,1), (0,1), (1,0), (0,0): keys 3, 2, 1, 0 (x is bit 0, y bit 1).
  const std::vector<double> corners = {1, 1, 0, 1, 1, 0, 0, 0};
  EXPECT_EQ(ZOrder(corners.data(), 4, 2), (std::vector<uint32_t>{3, 2, 1, 0}));
  // Equal keys keep index order; one point and zero points are trivial.
  const std::vector<double> same = {5, 5, 5};
  EXPECT_EQ(ZOrder(same.data(), 3, 1), (std::vector<uint32_t>{0, 1, 2}));
  EXPECT_EQ(ZOrder(same.data(), 1, 1), (std::vector<uint32_t>{0}));
  EXPECT_TRUE(ZOrder(same.data(), 0, 1).empty());
}

TEST(ZOrder, IsAPermutationThatKeepsNeighboursClose) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  constexpr size_t kN = 4096, kDim = 3;
  std::vector<double> points(kN * kDim);
  for (double& x : points) x = u(rng);
  const std::vector<uint32_t> order = ZOrder(points.data(), kN, kDim);
  std::vector<uint32_t> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = 0; i < kN; ++i) ASSERT_EQ(sorted[i], i);
  // Consecutive points in Z-order are far closer than in index order.
  auto mean_step = [&](const std::vector<uint32_t>& o) {
    double total = 0.0;
    for (size_t i = 1; i < kN; ++i) {
      double d2 = 0.0;
      for (size_t d = 0; d < kDim; ++d) {
        const double diff = points[o[i] * kDim + d] - points[o[i - 1] * kDim + d];
        d2 += diff * diff;
      }
      total += std::sqrt(d2);
    }
    return total / (kN - 1);
  };
  std::vector<uint32_t> identity(kN);
  for (size_t i = 0; i < kN; ++i) identity[i] = static_cast<uint32_t>(i);
  EXPECT_LT(mean_step(order), 0.25 * mean_step(identity));
}

TEST(AllNeighbours, AllPointsWhenKIsN) {
  const std::vector<double> points = TiedPoints(40, 1, 9);
  const Lists expected = BruteForce(points, 1, 40);
  const Lists got = Search(points, 1, 40, AllNeighboursMethod::kSortedWindow);
  EXPECT_EQ(got.idx, expected.idx);
  EXPECT_EQ(got.d2, expected.d2);
}

TEST(AllNeighbours, RejectsBadArgumentsAndStopsWhenThePollFails) {
  const std::vector<double> points = TiedPoints(10, 2, 1);
  std::vector<uint32_t> idx(200);
  std::vector<double> d2(200);
  EXPECT_THAT(
      AllNearestNeighbours(points, 2, 11, AllNeighboursMethod::kAuto, idx.data(), d2.data()),
      StatusIs(absl::StatusCode::kInvalidArgument));  // k > n = 10
  EXPECT_THAT(
      AllNearestNeighbours(points, 2, 2, AllNeighboursMethod::kSortedWindow, idx.data(), d2.data()),
      StatusIs(absl::StatusCode::kInvalidArgument));  // the window is 1D only
  for (AllNeighboursMethod method :
       {AllNeighboursMethod::kSortedWindow, AllNeighboursMethod::kKdTree}) {
    EXPECT_THAT(AllNearestNeighbours(points, 1, 2, method, idx.data(), d2.data(),
                                     [] { return absl::CancelledError("stop"); }),
                StatusIs(absl::StatusCode::kCancelled));
  }
}

// SortedNearestNeighbours1D hands out its sort, the points by (value,
// index), and the window's lists in it: row p is point order[p], whose
// neighbours are the brute force's, as positions, bit for bit.
TEST(SortedNeighbours, ListsAreTheBruteForceListsInTheSortOrder) {
  const std::vector<double> x = {0.5, -1.0, 0.5, 2.0, -1.0, 0.0};
  std::vector<uint32_t> idx(x.size() * 2);
  std::vector<double> d2(x.size() * 2);
  std::vector<uint32_t> order = {7};
  ASSERT_TRUE(SortedNearestNeighbours1D(x, 2, idx.data(), d2.data(), &order).ok());
  EXPECT_EQ(order, (std::vector<uint32_t>{1, 4, 5, 0, 2, 3}));
  for (size_t k : {size_t{1}, size_t{2}, size_t{10}, size_t{37}}) {
    SCOPED_TRACE(k);
    const std::vector<double> points = TiedPoints(1200, 1, 11);
    const Lists expected = BruteForce(points, 1, k);
    Lists got{std::vector<uint32_t>(points.size() * k), std::vector<double>(points.size() * k)};
    ASSERT_TRUE(
        SortedNearestNeighbours1D(points, k, got.idx.data(), got.d2.data(), &order).ok());
    ASSERT_EQ(order.size(), points.size());
    for (size_t p = 0; p < order.size(); ++p) {
      for (size_t q = 0; q < k; ++q) {
        ASSERT_EQ(order[got.idx[p * k + q]], expected.idx[order[p] * k + q]) << p << " " << q;
        ASSERT_EQ(got.d2[p * k + q], expected.d2[order[p] * k + q]) << p << " " << q;
      }
    }
  }
}

TEST(SortedNeighbours, RejectsBadKAndStopsWhenThePollFails) {
  const std::vector<double> x = TiedPoints(10, 1, 2);
  std::vector<uint32_t> idx(200);
  std::vector<double> d2(200);
  std::vector<uint32_t> order;
  EXPECT_THAT(SortedNearestNeighbours1D(x, 11, idx.data(), d2.data(), &order),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(SortedNearestNeighbours1D(x, 0, idx.data(), d2.data(), &order),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(SortedNearestNeighbours1D(x, 2, idx.data(), d2.data(), &order,
                                        [] { return absl::CancelledError("stop"); }),
              StatusIs(absl::StatusCode::kCancelled));
}

}  // namespace
}  // namespace crirl
