// The inverse of an upper-triangular matrix, in place, by recursive 2 x 2
// blocks (X11 = R11^-1, X22 = R22^-1, X12 = -X11 R12 X22: two triangular
// matrix products per level, p^3 / 3 flops mostly in level-3 kernels).
// ECO-Q's certified QR range (core/steps/eco_q.cc) bounds sigma_min(R11)
// by 1 / ||R11^-1||_F; a triangular solve against the identity did 3x the
// flops (it does not know its right-hand side is triangular).
#ifndef CRIRL_CORE_LINALG_TRIANGULAR_INVERSE_H_
#define CRIRL_CORE_LINALG_TRIANGULAR_INVERSE_H_

#include "core/base/types.h"

namespace crirl {

// `r` is square, upper triangular (its strictly lower part is ignored and
// left as zeros), with a nonzero diagonal; it becomes R^-1. A zero on the
// diagonal gives infinities / NaNs, as a triangular solve would.
void InvertUpperTriangular(Matrix* r);

}  // namespace crirl

#endif  // CRIRL_CORE_LINALG_TRIANGULAR_INVERSE_H_
