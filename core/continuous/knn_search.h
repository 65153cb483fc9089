// k-nearest-neighbour search over a fixed point set (nanoflann kd-tree),
// shared by the kNN reward model and continuous CR-IRL's value estimate, and
// the all-points k-NN of the value estimate (a sorted sliding window in 1D).
#ifndef CRIRL_CORE_CONTINUOUS_KNN_SEARCH_H_
#define CRIRL_CORE_CONTINUOUS_KNN_SEARCH_H_

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "absl/status/status.h"

namespace crirl {

// Type-erases the kd-tree's compile-time dimension.
class Searcher {
 public:
  virtual ~Searcher() = default;
  // Writes up to k neighbours (sorted by the tree's distances) to idx/d2,
  // which have room for k; returns how many were found (min(k, n)).
  virtual size_t Search(const double* query, size_t k, uint32_t* idx, double* d2) const = 0;
  // Every point with squared distance <= d2_limit, as (index, d2), unsorted.
  virtual void SearchWithin(const double* query, double d2_limit,
                            std::vector<std::pair<uint32_t, double>>* out) const = 0;
};

// A Morton (Z-order) permutation of n points (row-major n x dim): the points
// sorted by their interleaved coordinate bits (each coordinate quantised to
// floor(63 / dim) bits, at most 21, over the points' bounding box; ties by
// index). Consecutive points in this order are close in space, so kd-tree
// searches issued in it revisit the same nodes and leaf points while they
// are in cache; each search's answer does not depend on the order.
// Dimensions beyond 63 do not enter the key.
std::vector<uint32_t> ZOrder(const double* points, size_t n, size_t dim);

// Sorts count neighbours by (d2, index), in place (insertion sort: k is small).
void SortByDistanceThenIndex(size_t count, uint32_t* idx, double* d2);

// A kd-tree over `points` (row-major, n x dim). Borrows `points`: it must
// outlive the searcher and not move.
std::unique_ptr<Searcher> MakeSearcher(const std::vector<double>& points, size_t dim);

// How AllNearestNeighbours searches. kAuto: the sorted window in 1D, the
// kd-tree otherwise. kSortedWindow needs dim = 1 (else InvalidArgument).
enum class AllNeighboursMethod { kAuto, kKdTree, kSortedWindow };

// The k nearest of every point of `points` (n x dim, row-major) among all n,
// itself included (1 <= k <= n): row j of idx / d2 (n x k, row-major, room
// for n * k) holds them sorted by (squared distance, index), and ties at the
// k-th distance go to the lowest indices, so that every method returns the
// same lists, bit for bit (squared distances as sum_d (x_d - y_d)^2 in
// dimension order, nanoflann's L2_Simple). The rule matters on real data:
// 1D LQG starts every episode at the same state.
//   kd-tree: n queries of k + 1 neighbours (the (k+1)-th tells whether a
//     point outside the k ties with the k-th); a tied query redoes a radius
//     search at the k-th distance. O(n log n) build, O(n (log n + k)).
//   sorted window (1D): one sort by (value, index), then per point a merge
//     outwards over the sorted neighbours and whole runs of equal values for
//     the ties. O(n log n + n k).
// `poll` (may be empty) is called every 4096 points; its error is returned.
absl::Status AllNearestNeighbours(const std::vector<double>& points, size_t dim, size_t k,
                                  AllNeighboursMethod method, uint32_t* idx, double* d2,
                                  const std::function<absl::Status()>& poll = {});

// 1D: AllNearestNeighbours' lists (the sorted window) labelled in the
// window's sort. *sorted_order receives the permutation that sorts the
// points `x` by (value, index); row p of idx / d2 then lists the neighbours
// of point sorted_order[p] as positions in that order (position q is point
// sorted_order[q]): the same neighbours, distances and (distance, point
// index) order as AllNearestNeighbours' row sorted_order[p]. Rows and
// neighbours close in x are close in memory, and the caller skips relabelling
// (continuous CR-IRL builds its averaging operator in this order). Same
// errors and polling as AllNearestNeighbours.
absl::Status SortedNearestNeighbours1D(std::span<const double> x, size_t k, uint32_t* idx,
                                       double* d2, std::vector<uint32_t>* sorted_order,
                                       const std::function<absl::Status()>& poll = {});

}  // namespace crirl

#endif  // CRIRL_CORE_CONTINUOUS_KNN_SEARCH_H_
