// Wire dataset headers for tests: the sizes and the discount, nothing else
// (add horizon, features, ... to the copy a test needs). gamma 0 leaves it
// unset.
#ifndef CRIRL_TESTS_SUPPORT_DATASET_HEADERS_H_
#define CRIRL_TESTS_SUPPORT_DATASET_HEADERS_H_

#include <cstdint>

#include "crirl/v1/crirl.pb.h"

namespace crirl::testutil {

inline v1::DatasetHeader FiniteHeader(int32_t num_states, int32_t num_actions,
                                      double gamma = 0.9) {
  v1::DatasetHeader header;
  header.mutable_finite()->set_num_states(num_states);
  header.mutable_finite()->set_num_actions(num_actions);
  header.set_gamma(gamma);
  return header;
}

inline v1::DatasetHeader ContinuousHeader(int32_t state_dim, int32_t action_dim,
                                          double gamma = 0.9) {
  v1::DatasetHeader header;
  header.mutable_continuous()->set_state_dim(state_dim);
  header.mutable_continuous()->set_action_dim(action_dim);
  header.set_gamma(gamma);
  return header;
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_DATASET_HEADERS_H_
