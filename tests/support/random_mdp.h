// A seeded random finite MDP for tests: two random successors per (s, a)
// with random weights in [0.1, 1) normalised, gamma 0.95, zero reward and a
// uniform initial state (one std::mt19937_64, so a seed always gives the
// same MDP).
#ifndef CRIRL_TESTS_SUPPORT_RANDOM_MDP_H_
#define CRIRL_TESTS_SUPPORT_RANDOM_MDP_H_

#include <cstdint>
#include <random>

#include "core/base/types.h"
#include "core/finite/finite_mdp.h"

namespace crirl::testutil {

inline FiniteMdp TwoSuccessorMdp(int32_t num_states, int32_t num_actions, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int32_t> state(0, num_states - 1);
  std::uniform_real_distribution<double> unit(0.1, 1.0);
  FiniteMdp mdp;
  mdp.num_states = num_states;
  mdp.num_actions = num_actions;
  mdp.gamma = 0.95;
  mdp.transitions.resize(static_cast<size_t>(num_states) * num_actions);
  for (auto& t : mdp.transitions) {
    const double a = unit(rng), b = unit(rng);
    t = {{state(rng), a / (a + b)}, {state(rng), b / (a + b)}};
  }
  mdp.reward = Matrix::Zero(num_states, num_actions);
  mdp.initial = Vector::Constant(num_states, 1.0 / num_states);
  return mdp;
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_RANDOM_MDP_H_
