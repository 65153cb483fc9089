#include "core/envs/car_on_hill.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "core/continuous/continuous_dataset.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/same_bits.h"
#include "tests/support/status_matchers.h"

namespace crirl::car_on_hill {
namespace {

using ::crirl::testutil::ExpectValidateNames;
using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

double MaxError(const State& a, const State& b) {
  return std::max(std::abs(a.position - b.position),
                  std::abs(a.velocity - b.velocity));
}

TEST(CarOnHill, HillAndItsDerivatives) {
  EXPECT_DOUBLE_EQ(Hill(-0.5), -0.25);
  EXPECT_DOUBLE_EQ(Hill(-1.0), 0.0);
  EXPECT_EQ(Hill(0.0), 0.0);
  EXPECT_DOUBLE_EQ(Hill(1.0), 1.0 / std::sqrt(6.0));
  EXPECT_EQ(HillSlope(-0.5), 0.0);  // the bottom of the valley
  EXPECT_EQ(HillSlope(0.0), 1.0);   // continuous at 0 ...
  EXPECT_NEAR(HillSlope(-1e-12), 1.0, 1e-11);
  EXPECT_EQ(HillCurvature(-1e-12), 2.0);  // ... but Hill'' jumps
  EXPECT_EQ(HillCurvature(0.0), 0.0);
  // Central differences away from the kink.
  for (const double p : {-0.9, -0.3, 0.2, 0.7, 0.95}) {
    SCOPED_TRACE(p);
    const double h = 1e-5;
    EXPECT_NEAR(HillSlope(p), (Hill(p + h) - Hill(p - h)) / (2 * h), 1e-8);
    EXPECT_NEAR(HillCurvature(p), (HillSlope(p + h) - HillSlope(p - h)) / (2 * h),
                1e-7);
  }
}

TEST(CarOnHill, DerivativeIsTheThesisFormula) {
  const CarOnHillSpec spec;
  const State s{0.4, -1.5};
  const double h1 = HillSlope(0.4), h2 = HillCurvature(0.4);
  const double d = 1.0 + h1 * h1;
  const State ds = Derivative(spec, s, 3.0);
  EXPECT_EQ(ds.position, -1.5);
  EXPECT_NEAR(ds.velocity, 3.0 / d - 9.81 * h1 / d - 2.25 * h1 * h2 / d, 1e-14);
  // The action is clipped to [-4, 4].
  EXPECT_EQ(Derivative(spec, s, 10.0).velocity, Derivative(spec, s, 4.0).velocity);
  EXPECT_EQ(Derivative(spec, s, -7.0).velocity, Derivative(spec, s, -4.0).velocity);
}

TEST(CarOnHill, ValleyBottomIsAnEquilibrium) {
  const CarOnHillSpec spec;
  const State s = Integrate(spec, {-0.5, 0.0}, 0.0);
  EXPECT_EQ(s.position, -0.5);
  EXPECT_EQ(s.velocity, 0.0);
  // Pushing right from rest moves the car right.
  const State r = Integrate(spec, {-0.5, 0.0}, 4.0);
  EXPECT_GT(r.position, -0.5);
  EXPECT_GT(r.velocity, 0.0);
}

TEST(CarOnHill, TerminalRulesAndRewards) {
  EXPECT_FALSE(IsTerminal({0.0, 0.0}));
  EXPECT_FALSE(IsTerminal({1.0, 3.0}));  // the bounds themselves are inside
  EXPECT_FALSE(IsTerminal({-1.0, -3.0}));
  EXPECT_TRUE(IsTerminal({1.01, 0.0}));
  EXPECT_TRUE(IsTerminal({-1.01, 0.0}));
  EXPECT_TRUE(IsTerminal({0.0, 3.01}));
  EXPECT_TRUE(IsTerminal({0.0, -3.01}));
  // (5.7)
  EXPECT_EQ(Reward({1.01, 2.0}), 1.0);    // top of the hill, slow enough
  EXPECT_EQ(Reward({1.01, 3.0}), 1.0);    // |v| <= 3 still counts
  EXPECT_EQ(Reward({1.01, 3.01}), -1.0);  // too fast at the top
  EXPECT_EQ(Reward({-1.01, 0.0}), -1.0);  // fell off the left
  EXPECT_EQ(Reward({0.3, -3.5}), -1.0);   // too fast anywhere
  EXPECT_EQ(Reward({0.3, 1.0}), 0.0);
  EXPECT_EQ(Reward({1.0, 0.0}), 0.0);

  const CarOnHillSpec spec;
  const Transition crash = Step(spec, {-0.99, -2.9}, 4.0);
  EXPECT_TRUE(crash.terminal);
  EXPECT_EQ(crash.reward, -1.0);
  const Transition goal = Step(spec, {0.97, 1.0}, 4.0);
  EXPECT_TRUE(goal.terminal);
  EXPECT_EQ(goal.reward, 1.0);
  const Transition inside = Step(spec, {-0.5, 0.0}, 4.0);
  EXPECT_FALSE(inside.terminal);
  EXPECT_EQ(inside.reward, 0.0);
  // Out-of-range actions are clipped.
  const Transition clipped = Step(spec, {-0.2, 0.5}, 9.0);
  EXPECT_EQ(clipped.next.position, Step(spec, {-0.2, 0.5}, 4.0).next.position);
  EXPECT_EQ(clipped.next.velocity, Step(spec, {-0.2, 0.5}, 4.0).next.velocity);
}

TEST(CarOnHill, IntegratorMatchesAFineReference) {
  CarOnHillSpec fine;  // the default 1e-3 s internal step
  CarOnHillSpec reference;
  reference.integration_step = 1e-5;
  CarOnHillSpec plain = fine;
  plain.split_at_kink = false;

  // Over a grid of states and actions, including decision steps that cross
  // p = 0: the split RK4 at 1e-3 s agrees with 1e-5 s to ~2e-10 (measured:
  // 1.9e-10 here, 24 of 297 steps crossing; 2.7e-10 on a 41 x 41 grid, the
  // same as for the steps that do not cross).
  double worst = 0.0, worst_plain = 0.0;
  int32_t crossings = 0;
  for (int32_t i = 0; i <= 10; ++i) {
    for (int32_t j = 0; j <= 8; ++j) {
      for (const double a : {-4.0, 0.0, 4.0}) {
        const State s{-1.0 + 0.2 * i, -3.0 + 0.75 * j};
        const State ref = Integrate(reference, s, a);
        worst = std::max(worst, MaxError(Integrate(fine, s, a), ref));
        worst_plain = std::max(worst_plain, MaxError(Integrate(plain, s, a), ref));
        if ((s.position < 0.0) != (ref.position < 0.0)) ++crossings;
      }
    }
  }
  EXPECT_GE(crossings, 20);
  EXPECT_LT(worst, 1e-9) << "split RK4 error " << worst;
  // Plain RK4 is first-order on the crossing step: its error is ~1e-3 or
  // more at the same step (measured: 1.4e-2, from p = 0, v = -3, a = -4).
  EXPECT_GT(worst_plain, 1e-3) << "plain RK4 error " << worst_plain;

  // An independent check of the splitting: plain RK4 converges (at first
  // order, with a phase-dependent constant) to the split solution as its
  // step shrinks. Measured: max error 1.4e-3 at 1e-4 s, 1.4e-4 at 1e-5 s.
  CarOnHillSpec plain_1e4 = plain, plain_1e5 = plain;
  plain_1e4.integration_step = 1e-4;
  plain_1e5.integration_step = 1e-5;
  double worst_1e4 = 0.0, worst_1e5 = 0.0;
  for (const State s : {State{0.0, -3.0}, State{0.1, -2.85}, State{-0.2, 3.0},
                        State{0.02, -0.5}}) {
    for (const double a : {-4.0, 4.0}) {
      const State split = Integrate(fine, s, a);
      worst_1e4 = std::max(worst_1e4, MaxError(Integrate(plain_1e4, s, a), split));
      worst_1e5 = std::max(worst_1e5, MaxError(Integrate(plain_1e5, s, a), split));
    }
  }
  EXPECT_LT(worst_1e5, 2e-4) << worst_1e5;
  EXPECT_LT(worst_1e5, 0.3 * worst_1e4) << worst_1e5 << " vs " << worst_1e4;
}

TEST(CarOnHill, ValidateNamesTheField) {
  CarOnHillSpec spec;
  EXPECT_TRUE(spec.Validate().ok());
  ExpectValidateNames(spec, {
      {"integration_step", [](CarOnHillSpec& s) { s.integration_step = 0.2; }},
      {"gamma", [](CarOnHillSpec& s) { s.gamma = 1.5; }},
      {"mass", [](CarOnHillSpec& s) { s.mass = 0.0; }},
      {"initial_state", [](CarOnHillSpec& s) { s.initial_state = {1.5, 0.0}; }},
      {"horizon", [](CarOnHillSpec& s) { s.horizon = 0; }},
  });

  ExpertOptions options;
  options.num_positions = 1;
  EXPECT_EQ(DpExpert::Solve(CarOnHillSpec(), options).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(DpExpert::Solve(CarOnHillSpec(), options).status().message(),
              HasSubstr("num_positions"));
}

TEST(CarOnHill, ValueIterationReportsNonConvergence) {
  ExpertOptions options;
  options.num_positions = 11;
  options.num_velocities = 11;
  options.max_iterations = 2;
  absl::StatusOr<DpExpert> expert = DpExpert::Solve(CarOnHillSpec(), options);
  EXPECT_THAT(expert.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT(expert.status().message(), HasSubstr("did not converge"));
}

// The default-grid expert (301 x 301) is solved once for the suite.
class CarOnHillExpert : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    absl::StatusOr<DpExpert> solved = DpExpert::Solve(CarOnHillSpec());
    ASSERT_TRUE(solved.ok()) << solved.status();
    expert_ = new DpExpert(*std::move(solved));
  }
  static void TearDownTestSuite() {
    delete expert_;
    expert_ = nullptr;
  }
  static const DpExpert& expert() { return *expert_; }

 private:
  static DpExpert* expert_;
};

DpExpert* CarOnHillExpert::expert_ = nullptr;

TEST_F(CarOnHillExpert, ValueIterationConverged) {
  EXPECT_LT(expert().residual(), expert().options().tolerance);
  EXPECT_GT(expert().iterations(), 10);
  EXPECT_EQ(expert().values().rows(), 301);
  EXPECT_EQ(expert().values().cols(), 301);
  EXPECT_LE(expert().values().maxCoeff(), 1.0);
  EXPECT_GE(expert().values().minCoeff(), -1.0);
  // Grid node (i, j) = (p, v) = (-1 + i dp, -3 + j dv); (150, 150) = (0, 0).
  EXPECT_DOUBLE_EQ(expert().Value({0.0, 0.0}), expert().values()(150, 150));
}

TEST_F(CarOnHillExpert, QValuesAtObviousStates) {
  // About to fall off the left whatever the action.
  EXPECT_EQ(expert().QValue({-0.99, -2.9}, 4.0), -1.0);
  EXPECT_EQ(expert().QValue({-0.99, -2.9}, -4.0), -1.0);
  // About to reach the top slowly: +1 now with either action; the tie goes
  // to -4.
  EXPECT_EQ(expert().QValue({0.97, 1.0}, 4.0), 1.0);
  EXPECT_EQ(expert().QValue({0.97, 1.0}, -4.0), 1.0);
  EXPECT_EQ(expert().Action({0.97, 1.0}), -4.0);
  // Near the top but too fast: +4 would exceed |v| = 3, braking is better.
  EXPECT_EQ(expert().QValue({0.9, 2.95}, 4.0), -1.0);
  EXPECT_EQ(expert().Action({0.9, 2.95}), -4.0);
  // From the valley bottom at rest the goal is reachable: value > 0.
  EXPECT_GT(expert().Value({-0.5, 0.0}), 0.3);
}

TEST_F(CarOnHillExpert, ReachesTheTopFromTheInitialState) {
  SamplingOptions options;
  options.num_episodes = 1;
  absl::StatusOr<ContinuousDataset> d = SampleEpisodes(expert(), 0.0, options);
  ASSERT_TRUE(d.ok()) << d.status();
  const ContinuousEpisode& e = d->episodes[0];
  EXPECT_TRUE(e.terminated);
  // Measured: 19 decision steps (1.9 s), the +1 on the 19th, so the
  // discounted return is 0.95^18 = 0.3972 (the thesis's FQI/ExtraTrees
  // expert is an approximation of this optimum). The first six actions
  // back up the left slope (-4), the 18th brakes to keep |v| <= 3 at the top.
  ASSERT_EQ(e.num_steps(), 19);
  EXPECT_EQ(e.rewards(18), 1.0);
  EXPECT_NEAR(DiscountedReturn(e, 0.95), std::pow(0.95, 18), 1e-12);
  for (int32_t t = 0; t < 6; ++t) EXPECT_EQ(e.actions(t, 0), -4.0) << t;
  EXPECT_EQ(e.actions(6, 0), 4.0);
  EXPECT_EQ(e.actions(17, 0), -4.0);
  // The interpolated value at s0 agrees with the realised return (grid
  // error ~1e-3).
  EXPECT_NEAR(expert().Value({-0.5, 0.0}), std::pow(0.95, 18), 3e-3);
  // The recorded transitions are those of the deterministic dynamics.
  for (Eigen::Index t = 0; t + 1 < e.num_steps(); ++t) {
    const Transition step =
        Step(expert().spec(), {e.states(t, 0), e.states(t, 1)}, e.actions(t, 0));
    EXPECT_EQ(step.next.position, e.states(t + 1, 0));
    EXPECT_EQ(step.next.velocity, e.states(t + 1, 1));
    EXPECT_EQ(e.rewards(t), 0.0);
  }
}

TEST_F(CarOnHillExpert, SamplingIsReproducible) {
  SamplingOptions options;
  options.num_episodes = 20;
  options.seed = 5;
  ContinuousDataset a;
  ASSERT_NO_FATAL_FAILURE(testutil::ExpectReproducibleSample(
      [&] { return SampleEpisodes(expert(), 0.2, options); }, 2, 1, 0.95, &a));
  bool any_off_grid_action = false;
  for (size_t i = 0; i < a.episodes.size(); ++i) {
    const ContinuousEpisode& e = a.episodes[i];
    EXPECT_EQ(e.states(0, 0), -0.5);
    EXPECT_EQ(e.states(0, 1), 0.0);
    EXPECT_LE(e.actions.cwiseAbs().maxCoeff(), 4.0);
    for (Eigen::Index t = 0; t < e.num_steps(); ++t) {
      if (std::abs(e.actions(t, 0)) != 4.0) any_off_grid_action = true;
    }
    // Only the last step of a terminated episode has a non-zero reward.
    const Eigen::Index last = e.num_steps() - 1;
    EXPECT_EQ(e.rewards.head(last).cwiseAbs().sum(), 0.0);
    if (e.terminated) {
      EXPECT_NE(e.rewards(last), 0.0);
    } else {
      EXPECT_EQ(e.num_steps(), 100);
    }
  }
  EXPECT_TRUE(any_off_grid_action);  // uniform random actions on [-4, 4]

  options.seed = 6;
  absl::StatusOr<ContinuousDataset> c = SampleEpisodes(expert(), 0.2, options);
  ASSERT_TRUE(c.ok());
  bool differs = false;
  for (size_t i = 0; i < c->episodes.size(); ++i) {
    differs |= c->episodes[i].actions.rows() != a.episodes[i].actions.rows() ||
               c->episodes[i].actions != a.episodes[i].actions;
  }
  EXPECT_TRUE(differs);

  // Bang-bang random actions.
  options.random_action = RandomAction::kExtremes;
  absl::StatusOr<ContinuousDataset> x = SampleEpisodes(expert(), 0.5, options);
  ASSERT_TRUE(x.ok());
  for (const auto& e : x->episodes) {
    EXPECT_EQ(e.actions.cwiseAbs().minCoeff(), 4.0);
  }
}

TEST_F(CarOnHillExpert, NoisyExpertsDegradeGracefully) {
  SamplingOptions options;
  options.num_episodes = 200;
  options.seed = 1;
  double previous = 1.0;
  // Measured (seed 1, 200 episodes): eps 0.1 -> mean return 0.312, 196/200
  // reach the top; eps 0.2 -> 0.198, 177/200.
  for (const double eps : {0.0, 0.1, 0.2}) {
    SCOPED_TRACE(eps);
    absl::StatusOr<ContinuousDataset> d = SampleEpisodes(expert(), eps, options);
    ASSERT_TRUE(d.ok());
    double mean = 0.0;
    int32_t successes = 0;
    for (const auto& e : d->episodes) {
      mean += DiscountedReturn(e, 0.95) / options.num_episodes;
      if (e.rewards(e.num_steps() - 1) > 0.0) ++successes;
    }
    EXPECT_LE(mean, previous + 1e-12);
    previous = mean;
    if (eps == 0.0) {
      EXPECT_NEAR(mean, std::pow(0.95, 18), 1e-12);
      EXPECT_EQ(successes, 200);
    } else if (eps == 0.1) {
      EXPECT_GT(mean, 0.25);
      EXPECT_GE(successes, 185);
    } else {
      EXPECT_GT(mean, 0.12);
      EXPECT_GE(successes, 160);
    }
  }
  EXPECT_THAT(SampleEpisodes(expert(), 1.5, options).status().message(),
              HasSubstr("epsilon"));
  options.num_episodes = 0;
  EXPECT_THAT(SampleEpisodes(expert(), 0.1, options).status().message(),
              HasSubstr("num_episodes"));
}

}  // namespace
}  // namespace crirl::car_on_hill
