#include "core/knn_search.h"

#include <nanoflann.hpp>

namespace crirl {
namespace {

constexpr size_t kLeafSize = 10;  // nanoflann leaf_max_size

// Row-major n x dim points, as nanoflann's dataset adaptor.
struct PointCloud {
  const double* data = nullptr;
  size_t n = 0;
  size_t dim = 0;
  size_t kdtree_get_point_count() const { return n; }
  double kdtree_get_pt(uint32_t idx, size_t d) const { return data[idx * dim + d]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;  // let nanoflann compute it
  }
};

// DIM > 0 fixes the dimension at compile time: nanoflann then keeps its
// per-query distance vector on the stack (DIM = -1 allocates one per query).
template <int32_t DIM>
class KdTreeSearcher final : public Searcher {
 public:
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<
      nanoflann::L2_Simple_Adaptor<double, PointCloud, double, uint32_t>, PointCloud, DIM,
      uint32_t>;
  KdTreeSearcher(const double* data, size_t n, size_t dim)
      : cloud_{data, n, dim},
        tree_(static_cast<int32_t>(dim), cloud_,
              nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize)) {}
  size_t Search(const double* query, size_t k, uint32_t* idx, double* d2) const override {
    nanoflann::KNNResultSet<double, uint32_t> result(k);
    result.init(idx, d2);
    tree_.findNeighbors(result, query, nanoflann::SearchParams());
    return result.size();
  }

 private:
  PointCloud cloud_;  // referenced by tree_: declared first, never moved
  Tree tree_;
};

}  // namespace

std::unique_ptr<Searcher> MakeSearcher(const std::vector<double>& points, size_t dim) {
  const double* data = points.data();
  const size_t n = points.size() / dim;
  switch (dim) {
    case 1:
      return std::make_unique<KdTreeSearcher<1>>(data, n, dim);
    case 2:
      return std::make_unique<KdTreeSearcher<2>>(data, n, dim);
    case 3:
      return std::make_unique<KdTreeSearcher<3>>(data, n, dim);
    case 4:
      return std::make_unique<KdTreeSearcher<4>>(data, n, dim);
    case 5:
      return std::make_unique<KdTreeSearcher<5>>(data, n, dim);
    case 6:
      return std::make_unique<KdTreeSearcher<6>>(data, n, dim);
    case 7:
      return std::make_unique<KdTreeSearcher<7>>(data, n, dim);
    case 8:
      return std::make_unique<KdTreeSearcher<8>>(data, n, dim);
    default:
      return std::make_unique<KdTreeSearcher<-1>>(data, n, dim);
  }
}

}  // namespace crirl
