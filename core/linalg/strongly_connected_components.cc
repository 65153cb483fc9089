#include "core/linalg/strongly_connected_components.h"

#include <algorithm>

namespace crirl {

std::vector<int32_t> StronglyConnectedComponents(const RowSparseMatrix& t, int32_t* num_components) {
  const int32_t n = static_cast<int32_t>(t.rows());
  std::vector<int32_t> index(n, -1), low(n, 0), comp(n, -1), stack;
  std::vector<char> on_stack(n, 0);
  struct Frame {
    int32_t v;
    RowSparseMatrix::InnerIterator it;
  };
  std::vector<Frame> call;
  int32_t counter = 0, ncomp = 0;
  for (int32_t root = 0; root < n; ++root) {
    if (index[root] >= 0) continue;
    call.push_back({root, RowSparseMatrix::InnerIterator(t, root)});
    index[root] = low[root] = counter++;
    stack.push_back(root);
    on_stack[root] = 1;
    while (!call.empty()) {
      Frame& f = call.back();
      bool descended = false;
      for (; f.it; ++f.it) {
        const int32_t w = static_cast<int32_t>(f.it.col());
        if (w == f.v || f.it.value() <= 0.0) continue;
        if (index[w] < 0) {
          ++f.it;
          index[w] = low[w] = counter++;
          stack.push_back(w);
          on_stack[w] = 1;
          call.push_back({w, RowSparseMatrix::InnerIterator(t, w)});
          descended = true;
          break;
        }
        if (on_stack[w]) low[f.v] = std::min(low[f.v], index[w]);
      }
      if (descended) continue;
      const int32_t v = f.v;
      if (low[v] == index[v]) {
        int32_t w;
        do {
          w = stack.back();
          stack.pop_back();
          on_stack[w] = 0;
          comp[w] = ncomp;
        } while (w != v);
        ++ncomp;
      }
      call.pop_back();
      if (!call.empty()) low[call.back().v] = std::min(low[call.back().v], low[v]);
    }
  }
  *num_components = ncomp;
  return comp;
}

}  // namespace crirl
