// Seeded random test inputs: entries i.i.d. N(0, scale^2), filled row by row
// from one std::mt19937_64, so a seed always gives the same matrix.
#ifndef CRIRL_TESTS_SUPPORT_RANDOM_MATRIX_H_
#define CRIRL_TESTS_SUPPORT_RANDOM_MATRIX_H_

#include <cstdint>
#include <random>

#include "core/base/types.h"

namespace crirl::testutil {

inline Matrix RandomMatrix(int64_t rows, int64_t cols, uint64_t seed, double scale = 1.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, scale);
  Matrix m(rows, cols);
  for (int64_t i = 0; i < rows; ++i) {
    for (int64_t j = 0; j < cols; ++j) m(i, j) = normal(rng);
  }
  return m;
}

inline Vector RandomVector(int64_t n, uint64_t seed) { return RandomMatrix(n, 1, seed).col(0); }

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_RANDOM_MATRIX_H_
