// The Taxi data the IRL baseline tests share (thesis 5.2.1): 300 episodes of
// the optimal policy (seed 5), the transition model estimated from them, the
// Taxi state features times a one-hot action as pair features phi, and the
// expert's empirical feature expectations mu_E.
#ifndef CRIRL_TESTS_CORE_BASELINES_TAXI_IRL_FIXTURE_H_
#define CRIRL_TESTS_CORE_BASELINES_TAXI_IRL_FIXTURE_H_

#include <cstdint>

#include "core/base/types.h"
#include "core/baselines/maxent_irl.h"
#include "core/baselines/transition_model.h"
#include "core/envs/taxi.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/trajectory.h"
#include "gtest/gtest.h"

namespace crirl::testutil {

struct TaxiIrlData {
  FiniteMdp mdp;
  Matrix expert;  // the optimal deterministic policy, |S| x |A|
  double optimal_return = 0.0;
  FiniteDataset data;
  TransitionModelResult model;  // model.mdp: the estimated MDP
  Matrix phi;  // (s, a) rows s * |A| + a, |A| * F columns
  Vector mu_e;
};

inline TaxiIrlData MakeTaxiIrlData() {
  TaxiIrlData d;
  d.mdp = taxi::Mdp();
  auto vi = ValueIteration(d.mdp, d.mdp.reward);
  EXPECT_TRUE(vi.ok()) << vi.status();
  d.expert = DeterministicPolicyMatrix(vi->greedy, d.mdp.num_actions);
  d.optimal_return = d.mdp.initial.dot(vi->v);
  SamplingOptions sampling;
  sampling.num_episodes = 300;
  sampling.horizon = taxi::kHorizon;
  sampling.seed = 5;
  auto data = SampleEpisodes(d.mdp, d.expert, sampling);
  EXPECT_TRUE(data.ok()) << data.status();
  d.data = *std::move(data);
  TransitionModelOptions tm;
  tm.absorbing_state = taxi::kAbsorbingState;
  auto model = EstimateTransitionModel(d.data, d.mdp.num_states, d.mdp.num_actions, tm);
  EXPECT_TRUE(model.ok()) << model.status();
  d.model = *std::move(model);
  const Matrix zeta = taxi::Features();
  const int32_t na = d.mdp.num_actions;
  d.phi = Matrix::Zero(d.mdp.num_states * na, zeta.cols() * na);
  for (int32_t s = 0; s < d.mdp.num_states; ++s) {
    for (int32_t a = 0; a < na; ++a) {
      d.phi.row(s * na + a).segment(a * zeta.cols(), zeta.cols()) = zeta.row(s);
    }
  }
  auto mu_e = EmpiricalFeatureExpectations(d.data, na, d.phi);
  EXPECT_TRUE(mu_e.ok()) << mu_e.status();
  d.mu_e = *std::move(mu_e);
  return d;
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_CORE_BASELINES_TAXI_IRL_FIXTURE_H_
