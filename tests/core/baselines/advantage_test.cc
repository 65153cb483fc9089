// ExpertAdvantage: the advantage of an optimal expert is <= 0, zero exactly on
// its actions, and as a reward it makes the expert optimal.
#include "core/baselines/advantage.h"

#include <cmath>
#include <cstdint>
#include <iostream>

#include "core/envs/taxi.h"
#include "core/finite/finite_mdp.h"
#include "gtest/gtest.h"
#include "tests/core/baselines/gridworld.h"

namespace crirl {
namespace {

TEST(ExpertAdvantage, NonPositiveAndZeroExactlyOnOptimalExpertActions) {
  const FiniteMdp mdp = gridworld::Make();
  auto vi = ValueIteration(mdp, mdp.reward);
  ASSERT_TRUE(vi.ok()) << vi.status();
  const Matrix expert = DeterministicPolicyMatrix(vi->greedy, mdp.num_actions);
  auto adv = ExpertAdvantage(mdp, expert);
  ASSERT_TRUE(adv.ok()) << adv.status();
  double on_expert = 0.0, gap = 1e300;
  for (int32_t s = 0; s < mdp.num_states; ++s) {
    for (int32_t a = 0; a < mdp.num_actions; ++a) {
      if (s == mdp.absorbing_state) {
        EXPECT_EQ(adv->advantage(s, a), 0.0);
      } else if (a == vi->greedy[s]) {
        on_expert = std::max(on_expert, std::abs(adv->advantage(s, a)));
      } else if (s != 15) {  // every action of the goal is optimal
        gap = std::min(gap, -adv->advantage(s, a));
      }
    }
  }
  std::cout << "max |A| on expert actions " << on_expert << ", min -A elsewhere " << gap
            << ", max A " << adv->max_advantage << "\n";
  // Measured: 2.2e-16 and 5.1e-3 (the perturbation of the planted reward).
  EXPECT_LT(on_expert, 1e-12);
  EXPECT_GT(gap, 1e-3);
  EXPECT_LT(adv->max_advantage, 1e-12);
  EXPECT_NEAR(adv->expected_return, mdp.initial.dot(vi->v), 1e-9);
}

TEST(ExpertAdvantage, PositiveForSuboptimalExpertAndMakesExpertOptimalAsReward) {
  const FiniteMdp mdp = gridworld::Make();
  const Matrix uniform = Matrix::Constant(mdp.num_states, mdp.num_actions, 0.25);
  auto adv = ExpertAdvantage(mdp, uniform);
  ASSERT_TRUE(adv.ok()) << adv.status();
  EXPECT_GT(adv->max_advantage, 0.01);
  // sum_a pi(a|s) A(s, a) = 0 for every policy.
  EXPECT_LT((uniform.cwiseProduct(adv->advantage)).rowwise().sum().cwiseAbs().maxCoeff(), 1e-12);

  auto vi = ValueIteration(mdp, mdp.reward);
  ASSERT_TRUE(vi.ok());
  auto opt = ExpertAdvantage(mdp, DeterministicPolicyMatrix(vi->greedy, mdp.num_actions));
  ASSERT_TRUE(opt.ok());
  auto on_adv = ValueIteration(mdp, opt->advantage);
  ASSERT_TRUE(on_adv.ok());
  for (int32_t s = 0; s < 15; ++s) EXPECT_EQ(on_adv->greedy[s], vi->greedy[s]) << "state " << s;
}

TEST(ExpertAdvantage, TaxiOptimalPolicyAdvantageReproducesOptimalReturn) {
  const FiniteMdp mdp = taxi::Mdp();
  auto vi = ValueIteration(mdp, mdp.reward);
  ASSERT_TRUE(vi.ok()) << vi.status();
  auto adv = ExpertAdvantage(mdp, DeterministicPolicyMatrix(vi->greedy, mdp.num_actions));
  ASSERT_TRUE(adv.ok()) << adv.status();
  std::cout << "Taxi: J* " << adv->expected_return << ", max A " << adv->max_advantage
            << ", min A " << adv->advantage.minCoeff() << "\n";
  EXPECT_LT(adv->max_advantage, 1e-9 * std::abs(adv->expected_return));
  // Planning on the advantage reward gives an optimal policy of the true task.
  auto on_adv = ValueIteration(mdp, adv->advantage);
  ASSERT_TRUE(on_adv.ok());
  auto eval = EvaluatePolicy(mdp, mdp.reward,
                             DeterministicPolicyMatrix(on_adv->greedy, mdp.num_actions));
  ASSERT_TRUE(eval.ok());
  EXPECT_NEAR(eval->expected_return, adv->expected_return, 1e-8 * std::abs(adv->expected_return));
}

}  // namespace
}  // namespace crirl
