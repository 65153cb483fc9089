#include "core/continuous/knn_search.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <utility>

#include <nanoflann.hpp>

#include "core/base/status_macros.h"

namespace crirl {
namespace {

constexpr size_t kLeafSize = 10;  // nanoflann leaf_max_size
constexpr size_t kPollEvery = 4096;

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
  void SearchWithin(const double* query, double d2_limit,
                    std::vector<std::pair<uint32_t, double>>* out) const override {
    // nanoflann keeps d2 < radius: the next double above the limit keeps <=.
    // (Its pruning is not exact at the boundary: callers add a slack.)
    const double radius = std::nextafter(d2_limit, std::numeric_limits<double>::infinity());
    tree_.radiusSearch(query, radius, *out, nanoflann::SearchParams(32, 0.0f, /*sorted=*/false));
  }

 private:
  PointCloud cloud_;  // referenced by tree_: declared first, never moved
  Tree tree_;
};

// The searcher for dim, with the dimension fixed at compile time for the
// dimensions listed in Dims (nanoflann's fastest case), dynamic otherwise.
template <int32_t... Dims>
std::unique_ptr<Searcher> MakeKdTreeSearcher(const double* data, size_t n, size_t dim,
                                             std::integer_sequence<int32_t, Dims...>) {
  std::unique_ptr<Searcher> out;
  ((dim == static_cast<size_t>(Dims) &&
    (out = std::make_unique<KdTreeSearcher<Dims>>(data, n, dim), true)) ||
   ...);
  if (out == nullptr) out = std::make_unique<KdTreeSearcher<-1>>(data, n, dim);
  return out;
}

inline bool Before(double d2a, uint32_t ia, double d2b, uint32_t ib) {
  return d2a < d2b || (d2a == d2b && ia < ib);
}

absl::Status PollAt(size_t j, const std::function<absl::Status()>& poll) {
  if (poll && j % kPollEvery == 0) return poll();
  return absl::OkStatus();
}

// Sorts `items` by (key, index) when they come in increasing index order:
// a stable LSD radix sort on the key (11-bit digits; a digit on which every
// key agrees is skipped), the same permutation as std::sort on the pairs in
// about a third of the time for the 1e4-1e6 points of a solve. Small inputs
// go to std::sort.
void SortByKeyThenIndex(std::vector<std::pair<uint64_t, uint32_t>>* items) {
  const size_t n = items->size();
  if (n < 1024) {
    std::sort(items->begin(), items->end());
    return;
  }
  constexpr int kDigitBits = 11;
  constexpr size_t kBuckets = size_t{1} << kDigitBits;
  uint64_t varying = 0;
  const uint64_t first = (*items)[0].first;
  for (const auto& item : *items) varying |= item.first ^ first;
  std::vector<std::pair<uint64_t, uint32_t>> buffer(n);
  std::pair<uint64_t, uint32_t>* src = items->data();
  std::pair<uint64_t, uint32_t>* dst = buffer.data();
  std::vector<size_t> start(kBuckets);
  for (int shift = 0; shift < 64; shift += kDigitBits) {
    if (((varying >> shift) & (kBuckets - 1)) == 0) continue;
    std::fill(start.begin(), start.end(), 0);
    for (size_t i = 0; i < n; ++i) ++start[(src[i].first >> shift) & (kBuckets - 1)];
    size_t sum = 0;
    for (size_t& c : start) {
      const size_t count = c;
      c = sum;
      sum += count;
    }
    for (size_t i = 0; i < n; ++i) dst[start[(src[i].first >> shift) & (kBuckets - 1)]++] = src[i];
    std::swap(src, dst);
  }
  if (src != items->data()) std::copy(src, src + n, items->data());
}

// A key whose unsigned order is the order of the doubles (finite or
// infinite, not NaN), with -0 and +0 equal as they compare.
uint64_t OrderedKey(double x) {
  const uint64_t bits = std::bit_cast<uint64_t>(x + 0.0);  // -0 + 0 = +0
  return (bits >> 63) != 0 ? ~bits : bits | (uint64_t{1} << 63);
}

absl::Status KdTreeNeighbours(const std::vector<double>& points, size_t dim, size_t k,
                              uint32_t* idx, double* d2,
                              const std::function<absl::Status()>& poll) {
  const size_t n = points.size() / dim;
  const std::unique_ptr<Searcher> tree = MakeSearcher(points, dim);
  // One more than k: a (k+1)-th at the k-th distance means a tie there.
  const size_t kq = std::min(k + 1, n);
  std::vector<uint32_t> qi(kq);
  std::vector<double> qd(kq);
  std::vector<std::pair<uint32_t, double>> within;
  for (size_t j = 0; j < n; ++j) {
    CRIRL_RETURN_IF_ERROR(PollAt(j, poll));
    const double* q = points.data() + j * dim;
    tree->Search(q, kq, qi.data(), qd.data());
    uint32_t* out_i = idx + j * k;
    double* out_d = d2 + j * k;
    // nanoflann prunes a node by a bounding distance summed up incrementally,
    // which can exceed a point's exact distance by a few ulps: a point tied
    // at the boundary may hide. Hence a relative slack on both the tie test
    // and the radius, and an exact filter on the (exactly computed) leaf
    // distances.
    const double big_d = qd[k - 1];
    const double slack = big_d * (1.0 + 1e-9) + std::numeric_limits<double>::denorm_min();
    bool tied = false;
    if (kq > k && qd[k] <= slack) {
      within.clear();
      tree->SearchWithin(q, slack, &within);
      within.erase(std::remove_if(within.begin(), within.end(),
                                  [big_d](const auto& p) { return p.second > big_d; }),
                   within.end());
      tied = within.size() >= k;
    }
    if (tied) {
      // Thousands of tied points on duplicated states: select, then sort k.
      auto before = [](const auto& a, const auto& b) {
        return Before(a.second, a.first, b.second, b.first);
      };
      const auto kth = within.begin() + static_cast<std::ptrdiff_t>(k);
      std::nth_element(within.begin(), kth - 1, within.end(), before);
      std::sort(within.begin(), kth, before);
      for (size_t q2 = 0; q2 < k; ++q2) {
        out_i[q2] = within[q2].first;
        out_d[q2] = within[q2].second;
      }
    } else {
      std::copy(qi.begin(), qi.begin() + static_cast<std::ptrdiff_t>(k), out_i);
      std::copy(qd.begin(), qd.begin() + static_cast<std::ptrdiff_t>(k), out_d);
      SortByDistanceThenIndex(k, out_i, out_d);
    }
  }
  return absl::OkStatus();
}

// Insertion sort of count neighbours by (d2, key(label)): k is small.
template <class Key>
void SortByDistanceThenKey(size_t count, uint32_t* label, double* d2, const Key& key) {
  for (size_t i = 1; i < count; ++i) {
    const uint32_t li = label[i];
    const uint32_t ki = key(li);
    const double di = d2[i];
    size_t j = i;
    for (; j > 0 && Before(di, ki, d2[j - 1], key(label[j - 1])); --j) {
      label[j] = label[j - 1];
      d2[j] = d2[j - 1];
    }
    label[j] = li;
    d2[j] = di;
  }
}

// 1D: points sorted by (value, index); the k nearest of sorted position p
// lie in a window around p. Runs of equal values (equal distances to any
// query) are crossed in one step, and within a run the positions are in
// index order, so the lowest tied indices are the first of each run.
// kSortedLabels: row p and its entries are sorted positions (the header's
// SortedNearestNeighbours1D); else point indices. Either way ties and the
// order within a row go by point index, so both label the same lists.
template <bool kSortedLabels>
absl::Status SortedWindowNeighbours(std::span<const double> x, size_t k, uint32_t* idx,
                                    double* d2, const std::function<absl::Status()>& poll,
                                    std::vector<uint32_t>* sorted_order) {
  const size_t n = x.size();
  std::vector<uint32_t> order(n);
  std::vector<double> v(n);
  {
    // (value, index) pairs sort in the same order as indices compared
    // through x, without an indirect load per comparison (as ordered keys).
    std::vector<std::pair<uint64_t, uint32_t>> keyed(n);
    for (size_t i = 0; i < n; ++i) keyed[i] = {OrderedKey(x[i]), static_cast<uint32_t>(i)};
    SortByKeyThenIndex(&keyed);
    for (size_t p = 0; p < n; ++p) {
      order[p] = keyed[p].second;
      v[p] = x[order[p]];
    }
  }
  // [run_start[p], run_end[p]): the run of values equal to v[p].
  std::vector<uint32_t> run_start(n), run_end(n);
  for (size_t p = 0; p < n; ++p)
    run_start[p] = p > 0 && v[p - 1] == v[p] ? run_start[p - 1] : static_cast<uint32_t>(p);
  for (size_t p = n; p-- > 0;)
    run_end[p] = p + 1 < n && v[p + 1] == v[p] ? run_end[p + 1] : static_cast<uint32_t>(p + 1);

  // label: what the lists store for sorted position pos; key: the point
  // index behind a label (ties and row order go by it).
  auto label = [&order](size_t pos) -> uint32_t {
    return kSortedLabels ? static_cast<uint32_t>(pos) : order[pos];
  };
  auto key = [&order](uint32_t l) -> uint32_t { return kSortedLabels ? order[l] : l; };
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<uint32_t> ties;
  for (size_t p = 0; p < n; ++p) {
    CRIRL_RETURN_IF_ERROR(PollAt(p, poll));
    const double q = v[p];
    // The same expression as the kd-tree's metric: (query - point)^2.
    auto dist = [&v, q](size_t pos) {
      const double diff = q - v[pos];
      return diff * diff;
    };
    // D = the k-th smallest distance: merge outwards, p itself first.
    size_t lo = p, hi = p + 1;
    double big_d = 0.0;
    for (size_t taken = 1; taken < k; ++taken) {
      const double dl = lo > 0 ? dist(lo - 1) : kInf;
      const double dr = hi < n ? dist(hi) : kInf;
      if (dl <= dr) {
        --lo;
        big_d = dl;
      } else {
        ++hi;
        big_d = dr;
      }
    }
    // [lo, hi) = {d2 <= D}, [a, b) = {d2 < D} (empty when D = 0).
    while (lo > 0 && dist(lo - 1) <= big_d) lo = run_start[lo - 1];
    while (hi < n && dist(hi) <= big_d) hi = run_end[hi];
    size_t a = lo, b = lo;
    if (big_d > 0.0) {
      a = p;
      b = p + 1;
      while (a > lo && dist(a - 1) < big_d) a = run_start[a - 1];
      while (b < hi && dist(b) < big_d) b = run_end[b];
    }
    // The tied [lo, a) and [b, hi) are whole runs: take the first t of each,
    // then the t lowest indices of those.
    const size_t t = k - (b - a);
    ties.clear();
    auto take_runs = [&](size_t from, size_t to) {
      for (size_t s = from; s < to; s = run_end[s]) {
        const size_t e = std::min<size_t>(run_end[s], s + t);
        for (size_t pos = s; pos < e; ++pos) ties.push_back(label(pos));
      }
    };
    take_runs(lo, a);
    take_runs(b, hi);
    if (ties.size() > t) {
      std::nth_element(ties.begin(), ties.begin() + static_cast<std::ptrdiff_t>(t - 1),
                       ties.end(), [&key](uint32_t l, uint32_t m) { return key(l) < key(m); });
    }
    const size_t row = label(p);
    uint32_t* oi = idx + row * k;
    double* od = d2 + row * k;
    size_t c = 0;
    if (a < b) {
      // [a, b) around p, merged outwards by distance: the sort below then
      // only reorders equal distances (it would give the same lists from
      // any order, in more moves).
      size_t l = p, r = p;
      while (l > a || r < b) {
        const double dl = l > a ? dist(l - 1) : kInf;
        const double dr = r < b ? dist(r) : kInf;
        if (dr <= dl) {
          oi[c] = label(r);
          od[c++] = dr;
          ++r;
        } else {
          --l;
          oi[c] = label(l);
          od[c++] = dl;
        }
      }
    }
    for (size_t q2 = 0; q2 < t; ++q2, ++c) {
      oi[c] = ties[q2];
      od[c] = big_d;
    }
    SortByDistanceThenKey(k, oi, od, key);
  }
  if (sorted_order != nullptr) *sorted_order = std::move(order);
  return absl::OkStatus();
}

absl::Status CheckNeighbourCount(size_t n, size_t k) {
  if (k < 1 || k > n) return absl::InvalidArgumentError("k: must be in [1, number of points]");
  return absl::OkStatus();
}

}  // namespace

std::vector<uint32_t> ZOrder(const double* points, size_t n, size_t dim) {
  std::vector<uint32_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = static_cast<uint32_t>(i);
  const size_t used = std::min<size_t>(dim, 63);
  if (n < 2 || used == 0) return order;
  const int bits = static_cast<int>(std::min<size_t>(21, 63 / used));
  const double cells = static_cast<double>((uint64_t{1} << bits) - 1);
  std::vector<double> lo(used, std::numeric_limits<double>::infinity());
  std::vector<double> scale(used, 0.0);
  {
    std::vector<double> hi(used, -std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < n; ++i) {
      for (size_t d = 0; d < used; ++d) {
        lo[d] = std::min(lo[d], points[i * dim + d]);
        hi[d] = std::max(hi[d], points[i * dim + d]);
      }
    }
    for (size_t d = 0; d < used; ++d) {
      const double span = hi[d] - lo[d];
      scale[d] = span > 0.0 && std::isfinite(span) ? cells / span : 0.0;
    }
  }
  std::vector<std::pair<uint64_t, uint32_t>> keyed(n);
  for (size_t i = 0; i < n; ++i) {
    uint64_t key = 0;
    for (size_t d = 0; d < used; ++d) {
      const double x = (points[i * dim + d] - lo[d]) * scale[d];
      const uint64_t cell = x > 0.0 ? static_cast<uint64_t>(std::min(x, cells)) : 0;
      for (int b = 0; b < bits; ++b) key |= ((cell >> b) & 1u) << (b * used + d);
    }
    keyed[i] = {key, static_cast<uint32_t>(i)};
  }
  SortByKeyThenIndex(&keyed);
  for (size_t i = 0; i < n; ++i) order[i] = keyed[i].second;
  return order;
}

void SortByDistanceThenIndex(size_t count, uint32_t* idx, double* d2) {
  SortByDistanceThenKey(count, idx, d2, [](uint32_t i) { return i; });
}

std::unique_ptr<Searcher> MakeSearcher(const std::vector<double>& points, size_t dim) {
  return MakeKdTreeSearcher(points.data(), points.size() / dim, dim,
                            std::integer_sequence<int32_t, 1, 2, 3, 4, 5, 6, 7, 8>());
}

absl::Status AllNearestNeighbours(const std::vector<double>& points, size_t dim, size_t k,
                                  AllNeighboursMethod method, uint32_t* idx, double* d2,
                                  const std::function<absl::Status()>& poll) {
  if (dim == 0 || points.size() % dim != 0) {
    return absl::InvalidArgumentError("points: size is not a multiple of dim >= 1");
  }
  CRIRL_RETURN_IF_ERROR(CheckNeighbourCount(points.size() / dim, k));
  if (method == AllNeighboursMethod::kSortedWindow && dim != 1) {
    return absl::InvalidArgumentError("method: the sorted window needs dim = 1");
  }
  if (method == AllNeighboursMethod::kSortedWindow ||
      (method == AllNeighboursMethod::kAuto && dim == 1)) {
    return SortedWindowNeighbours<false>(points, k, idx, d2, poll, nullptr);
  }
  return KdTreeNeighbours(points, dim, k, idx, d2, poll);
}

absl::Status SortedNearestNeighbours1D(std::span<const double> x, size_t k, uint32_t* idx,
                                       double* d2, std::vector<uint32_t>* sorted_order,
                                       const std::function<absl::Status()>& poll) {
  CRIRL_RETURN_IF_ERROR(CheckNeighbourCount(x.size(), k));
  return SortedWindowNeighbours<true>(x, k, idx, d2, poll, sorted_order);
}

}  // namespace crirl
