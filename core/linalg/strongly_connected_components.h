// Strongly connected components of a sparse matrix's graph: the ECO-R
// projector's closed classes (core/steps/eco_r_projector.h).
#ifndef CRIRL_CORE_LINALG_STRONGLY_CONNECTED_COMPONENTS_H_
#define CRIRL_CORE_LINALG_STRONGLY_CONNECTED_COMPONENTS_H_

#include <cstdint>
#include <vector>

#include "core/base/types.h"

namespace crirl {

// Strongly connected components of the graph with an edge i -> j for every
// stored positive T(i, j), i != j (iterative Tarjan): the component id of
// each row, 0 .. *num_components - 1, in reverse topological order (which
// the projector does not rely on).
std::vector<int32_t> StronglyConnectedComponents(const RowSparseMatrix& t, int32_t* num_components);

}  // namespace crirl

#endif  // CRIRL_CORE_LINALG_STRONGLY_CONNECTED_COMPONENTS_H_
