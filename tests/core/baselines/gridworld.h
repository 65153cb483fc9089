// A small slippery gridworld with a planted reward, shared by the baseline
// tests. Cells are states 0 .. size^2 - 1 (row-major), state size^2 is
// absorbing. Actions 0 up, 1 down, 2 left, 3 right: the intended move with
// probability 1 - slip, each other direction with slip / 3; a move into the
// border stays. Any action in the goal (last cell) ends the episode with
// reward +1; elsewhere the reward is -0.1 plus a fixed seeded perturbation in
// [-0.02, 0.02] per (s, a) that breaks ties between optimal actions.
#ifndef CRIRL_TESTS_CORE_BASELINES_GRIDWORLD_H_
#define CRIRL_TESTS_CORE_BASELINES_GRIDWORLD_H_

#include <cstdint>
#include <map>
#include <random>
#include <vector>

#include "core/base/types.h"
#include "core/finite/finite_mdp.h"

namespace crirl::gridworld {

struct Spec {
  int32_t size = 4;
  double slip = 0.2;
  double gamma = 0.9;
  uint64_t seed = 7;
};

inline FiniteMdp Make(const Spec& spec = {}) {
  const int32_t n = spec.size, cells = n * n, na = 4;
  FiniteMdp mdp;
  mdp.num_states = cells + 1;
  mdp.num_actions = na;
  mdp.gamma = spec.gamma;
  mdp.absorbing_state = cells;
  mdp.reward = Matrix::Zero(cells + 1, na);
  mdp.transitions.resize(static_cast<size_t>(cells + 1) * na);
  std::mt19937_64 rng(spec.seed);
  const int32_t goal = cells - 1;
  const int32_t dr[4] = {-1, 1, 0, 0}, dc[4] = {0, 0, -1, 1};
  for (int32_t s = 0; s <= cells; ++s) {
    for (int32_t a = 0; a < na; ++a) {
      auto& row = mdp.transitions[static_cast<size_t>(s) * na + a];
      if (s == cells || s == goal) {
        row = {{cells, 1.0}};
        if (s == goal) mdp.reward(s, a) = 1.0;
        continue;
      }
      // Hand-made uniform in [0, 1) so the world is the same on every library.
      const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
      mdp.reward(s, a) = -0.1 + 0.04 * (u - 0.5);
      std::map<int32_t, double> next;
      for (int32_t d = 0; d < na; ++d) {
        const double p = d == a ? 1.0 - spec.slip : spec.slip / 3.0;
        if (p == 0.0) continue;
        int32_t r = s / n + dr[d], c = s % n + dc[d];
        if (r < 0 || r >= n || c < 0 || c >= n) r = s / n, c = s % n;
        next[r * n + c] += p;
      }
      row.assign(next.begin(), next.end());
    }
  }
  mdp.initial = Vector::Zero(cells + 1);
  mdp.initial.head(cells - 1).setConstant(1.0 / (cells - 1));
  return mdp;
}

// State-action one-hot features ((|S| |A|) x (|S| |A|)), zero at the absorbing state.
inline Matrix OneHotPairFeatures(const FiniteMdp& mdp) {
  const int64_t rows = static_cast<int64_t>(mdp.num_states) * mdp.num_actions;
  Matrix phi = Matrix::Identity(rows, rows);
  if (mdp.absorbing_state >= 0) {
    for (int32_t a = 0; a < mdp.num_actions; ++a) {
      const int64_t r = static_cast<int64_t>(mdp.absorbing_state) * mdp.num_actions + a;
      phi(r, r) = 0.0;
    }
  }
  return phi;
}

// The reward table as one feature column (row s * |A| + a).
inline Matrix RewardFeature(const FiniteMdp& mdp) {
  Matrix phi(static_cast<int64_t>(mdp.num_states) * mdp.num_actions, 1);
  for (int32_t s = 0; s < mdp.num_states; ++s)
    for (int32_t a = 0; a < mdp.num_actions; ++a)
      phi(static_cast<int64_t>(s) * mdp.num_actions + a, 0) = mdp.reward(s, a);
  return phi;
}

}  // namespace crirl::gridworld

#endif  // CRIRL_TESTS_CORE_BASELINES_GRIDWORLD_H_
