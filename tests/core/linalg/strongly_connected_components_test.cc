#include "core/linalg/strongly_connected_components.h"

#include <cstdint>
#include <vector>

#include <Eigen/SparseCore>

#include "gtest/gtest.h"

namespace crirl {
namespace {

// T with the given (row, col, value) entries, n x n in compressed rows.
RowSparseMatrix Graph(int32_t n, const std::vector<Eigen::Triplet<double>>& entries) {
  RowSparseMatrix t(n, n);
  t.setFromTriplets(entries.begin(), entries.end());
  return t;
}

TEST(StronglyConnectedComponents, CyclesAreOneComponentAndSelfLoopsAloneAreTheirOwn) {
  // 0 <-> 1 -> 2 <-> 3, and 4 with only a self loop.
  const RowSparseMatrix t =
      Graph(5, {{0, 1, 0.5}, {1, 0, 0.2}, {1, 2, 0.3}, {2, 3, 1.0}, {3, 2, 0.4}, {4, 4, 1.0}});
  int32_t num_components = -1;
  const std::vector<int32_t> comp = StronglyConnectedComponents(t, &num_components);
  ASSERT_EQ(comp.size(), 5u);
  EXPECT_EQ(num_components, 3);
  EXPECT_EQ(comp[0], comp[1]);
  EXPECT_EQ(comp[2], comp[3]);
  EXPECT_NE(comp[0], comp[2]);
  EXPECT_NE(comp[4], comp[0]);
  EXPECT_NE(comp[4], comp[2]);
  for (int32_t c : comp) {
    EXPECT_GE(c, 0);
    EXPECT_LT(c, num_components);
  }
}

TEST(StronglyConnectedComponents, OnlyPositiveEntriesAreEdges) {
  // A stored zero and a negative entry close no cycle.
  const RowSparseMatrix t = Graph(2, {{0, 1, 0.0}, {1, 0, -1.0}});
  int32_t num_components = -1;
  const std::vector<int32_t> comp = StronglyConnectedComponents(t, &num_components);
  EXPECT_EQ(num_components, 2);
  EXPECT_NE(comp[0], comp[1]);
}

TEST(StronglyConnectedComponents, IdsAreInReverseTopologicalOrder) {
  // The chain 0 -> 1 -> 2: the sink is completed first.
  const RowSparseMatrix t = Graph(3, {{0, 1, 1.0}, {1, 2, 1.0}});
  int32_t num_components = -1;
  const std::vector<int32_t> comp = StronglyConnectedComponents(t, &num_components);
  EXPECT_EQ(num_components, 3);
  EXPECT_EQ(comp, (std::vector<int32_t>{2, 1, 0}));
}

}  // namespace
}  // namespace crirl
