// k-nearest-neighbour search over a fixed point set (nanoflann kd-tree),
// shared by the kNN reward model and continuous CR-IRL's value estimate.
#ifndef CRIRL_CORE_KNN_SEARCH_H_
#define CRIRL_CORE_KNN_SEARCH_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace crirl {

// Type-erases the kd-tree's compile-time dimension.
class Searcher {
 public:
  virtual ~Searcher() = default;
  // Writes up to k neighbours (sorted by the tree's distances) to idx/d2,
  // which have room for k; returns how many were found (min(k, n)).
  virtual size_t Search(const double* query, size_t k, uint32_t* idx, double* d2) const = 0;
};

// A kd-tree over `points` (row-major, n x dim). Borrows `points`: it must
// outlive the searcher and not move.
std::unique_ptr<Searcher> MakeSearcher(const std::vector<double>& points, size_t dim);

}  // namespace crirl

#endif  // CRIRL_CORE_KNN_SEARCH_H_
