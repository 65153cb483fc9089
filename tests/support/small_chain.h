// A small finite dataset (a random walk on a 6-state chain) and the job
// spec that solves it, for tests whose job must finish in milliseconds.
#ifndef CRIRL_TESTS_SUPPORT_SMALL_CHAIN_H_
#define CRIRL_TESTS_SUPPORT_SMALL_CHAIN_H_

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <utility>

#include "core/finite/trajectory.h"
#include "crirl/v1/crirl.pb.h"

namespace crirl::testutil {

// 12 episodes of 8 steps (seeded), mostly moving right.
inline FiniteDataset SmallChain(uint32_t seed = 3) {
  std::mt19937 rng(seed);
  FiniteDataset d;
  d.num_states = 6;
  d.num_actions = 2;
  d.gamma = 0.9;
  for (int e = 0; e < 12; ++e) {
    Episode ep;
    int s = static_cast<int>(rng() % 6);
    for (int t = 0; t < 8; ++t) {
      const int a = (rng() % 4 == 0) ? 0 : 1;  // mostly "right"
      ep.steps.push_back({s, a});
      s = a == 1 ? std::min(5, s + 1) : std::max(0, s - 1);
    }
    d.episodes.push_back(std::move(ep));
  }
  return d;
}

// Model-based ECO-R: with a tabular policy the model-free ECO-R are exactly
// zero (docs/algorithm.md), so the job would fail by design.
inline v1::JobSpec SmallSpec(const std::string& dataset_id) {
  v1::JobSpec spec;
  spec.set_dataset_id(dataset_id);
  spec.mutable_boltzmann()->set_eps(0.0);
  spec.set_eco_r_mode(v1::ECO_R_MODE_MODEL_BASED);
  spec.set_solver(v1::SOLVER_PATH_REDUCED);
  return spec;
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_SMALL_CHAIN_H_
