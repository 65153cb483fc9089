// The Car on the Hill domain (thesis 5.4; Ernst, Geurts and Wehenkel 2005).
//
// State s = (p, v), position and velocity; action a in [-4, 4] (the thesis
// admits the whole interval, the original formulation only {-4, 4}). The
// continuous-time dynamics are those printed in thesis 5.4:
//
//   p' = v,
//   v' = a / (m (1 + Hill'(p)^2)) - g Hill'(p) / (1 + Hill'(p)^2)
//        - v^2 Hill'(p) Hill''(p) / (1 + Hill'(p)^2),
//
// with m = 1, g = 9.81 and the hill (5.6)
//
//   Hill(p) = p^2 + p            for p < 0,
//             p / sqrt(1 + 5 p^2) for p >= 0.
//
// A decision is taken every 0.1 s; between decisions the ODE is integrated
// with the classical 4th-order Runge-Kutta method at a fine internal step
// (default 1e-3 s, i.e. 100 RK4 steps per decision). Hill' is continuous at
// p = 0 (both branches give 1) but Hill'' jumps from 2 to 0, so v' itself
// jumps (by v^2 at p = 0) and plain RK4 is only first-order accurate on the
// internal step that crosses p = 0: measured against a 1e-5 s reference,
// plain RK4 at 1e-3 s errs by up to 1.4e-2 in one 0.1 s decision step. So
// the integrator splits that internal step at the crossing (located by
// bisection) and integrates each part with its own branch of the hill; the
// error is then that of smooth RK4, <= 3e-10 at 1e-3 s (see
// car_on_hill_test.cc, IntegratorMatchesAFineReference, for the measured
// figures). CarOnHillSpec::split_at_kink = false gives plain RK4.
//
// Episodes: a state with |p| > 1 or |v| > 3 is terminal (the episode ends
// on the step that enters it). Reward (5.7), a function of the next state:
// -1 if p' < -1 or |v'| > 3, +1 if p' > 1 and |v'| <= 3, 0 otherwise.
// gamma = 0.95, s0 = (-0.5, 0), horizon 100 decision steps.
//
// The expert. The thesis approximates the optimal deterministic policy with
// FQI on 1000 random trajectories and 50 Extremely Randomized Trees. We use
// instead exact dynamic programming (value iteration) on a fine regular
// (p, v) grid over [-1, 1] x [-3, 3] with the two actions {-4, +4}, the
// value at off-grid successors interpolated bilinearly (a convex combination
// of grid values, so the Bellman operator stays a gamma-contraction and
// converges). Why: it is deterministic and reproducible (no randomised
// trees, no sampled training set), has a convergence certificate (the
// sup-norm residual) and is directly testable; restricting it to the two
// extreme actions loses little (minimum-time control of this control-affine
// system is bang-bang, the original formulation's action set). The policy at
// an arbitrary state is the greedy one-step look-ahead on the interpolated
// value: it integrates both actions from the actual state.
// Measured: from s0 the expert reaches the top in 19 decision steps with
// return 0.95^18 = 0.3972 on every grid from 101^2 to 601^2 points; the
// interpolated V(s0) differs from it by 1.2e-3 at the default 301^2 grid,
// which takes ~4 s to build and solve (ExpertOptions).
//
// The noisy expert of thesis 5.4: with probability eps a random action
// replaces the expert's, pi_eps = (1 - eps) pi_E + eps pi_random, pi_random
// uniform on [-4, 4] (the thesis's continuous action range; default) or
// uniform on {-4, 4} (RandomAction::kExtremes).
#ifndef CRIRL_CORE_ENVS_CAR_ON_HILL_H_
#define CRIRL_CORE_ENVS_CAR_ON_HILL_H_

#include <cstdint>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/continuous/continuous_dataset.h"

namespace crirl::car_on_hill {

inline constexpr double kMaxAction = 4.0;     // a in [-4, 4]
inline constexpr double kMaxPosition = 1.0;   // terminal beyond |p| > 1
inline constexpr double kMaxVelocity = 3.0;   // terminal beyond |v| > 3

struct State {
  double position = 0.0;
  double velocity = 0.0;
};

struct CarOnHillSpec {
  double mass = 1.0;
  double gravity = 9.81;
  double time_step = 0.1;  // seconds between decisions
  // RK4 internal step; the step actually used is time_step / N with
  // N = ceil(time_step / integration_step) (so N steps cover time_step
  // exactly).
  double integration_step = 1e-3;
  // Split the internal RK4 step that crosses p = 0 (where v' jumps) at the
  // crossing; false = plain RK4 (first-order accurate there).
  bool split_at_kink = true;
  double gamma = 0.95;
  int32_t horizon = 100;  // maximum decision steps per episode
  State initial_state{-0.5, 0.0};

  // mass, gravity >= 0 finite (mass > 0), time_step > 0, integration_step in
  // (0, time_step], gamma in (0, 1], horizon >= 1, initial state finite and
  // not terminal. InvalidArgument naming the field otherwise.
  absl::Status Validate() const;
};

// Hill(p) (5.6) and its first and second derivatives. Hill''(0) is the
// p >= 0 branch's value, 0.
double Hill(double p);
double HillSlope(double p);      // Hill'(p): 2 p + 1, or (1 + 5 p^2)^{-3/2}
double HillCurvature(double p);  // Hill''(p): 2, or -15 p (1 + 5 p^2)^{-5/2}

// (p', v') of the thesis's ODE, with the action clipped to [-4, 4].
State Derivative(const CarOnHillSpec& spec, const State& s, double action);

// One decision step: RK4 over spec.time_step at the internal step, action
// clipped to [-4, 4] and held constant. No terminal check (the successor may
// be outside the state bounds).
State Integrate(const CarOnHillSpec& spec, const State& s, double action);

// |p| > 1 or |v| > 3.
bool IsTerminal(const State& s);
// The reward (5.7) of a transition into `next`.
double Reward(const State& next);

struct Transition {
  State next;
  double reward = 0.0;
  bool terminal = false;
};
Transition Step(const CarOnHillSpec& spec, const State& s, double action);

struct ExpertOptions {
  // Grid points over p in [-1, 1] and v in [-3, 3] (both >= 2).
  int32_t num_positions = 301;
  int32_t num_velocities = 301;
  // Value iteration stops when max |V_{k+1} - V_k| < tolerance.
  double tolerance = 1e-9;
  int32_t max_iterations = 100000;
  absl::Status Validate() const;
};

// The grid-DP expert (see the file comment).
class DpExpert {
 public:
  // Builds the grid transitions (2 RK4 integrations per node) and runs value
  // iteration. InvalidArgument on bad spec / options, FailedPrecondition if
  // value iteration does not converge within max_iterations.
  static absl::StatusOr<DpExpert> Solve(const CarOnHillSpec& spec,
                                        const ExpertOptions& options = {});

  // V at a state inside [-1, 1] x [-3, 3] by bilinear interpolation of the
  // grid values (states outside are clamped to the grid).
  double Value(const State& s) const;
  // Q(s, a) = r(s') + gamma V(s') for a non-terminal successor s' of the
  // actual dynamics, r(s') for a terminal one.
  double QValue(const State& s, double action) const;
  // argmax_{a in {-4, +4}} QValue(s, a); ties go to -4.
  double Action(const State& s) const;

  const CarOnHillSpec& spec() const { return spec_; }
  const ExpertOptions& options() const { return options_; }
  // Grid values: values()(i, j) = V(p_i, v_j).
  const Matrix& values() const { return values_; }
  int32_t iterations() const { return iterations_; }
  double residual() const { return residual_; }

 private:
  DpExpert() = default;

  CarOnHillSpec spec_;
  ExpertOptions options_;
  Matrix values_;
  int32_t iterations_ = 0;
  double residual_ = 0.0;
};

// The random action of the eps-noisy expert.
enum class RandomAction {
  kUniform,   // uniform on [-4, 4] (thesis 5.4's action range)
  kExtremes,  // -4 or +4 with probability 1/2 each
};

struct SamplingOptions {
  int32_t num_episodes = 20;  // N = 20 in thesis 5.4
  uint64_t seed = 1;
  RandomAction random_action = RandomAction::kUniform;
  absl::Status Validate() const;
};

// Episodes of the eps-noisy expert from spec.initial_state(): at each step,
// with probability eps a random action (options.random_action), otherwise
// expert.Action(s). Each step records s_t = (p, v) (2 columns), a_t
// (1 column) and r_t = Reward(s_{t+1}); an episode ends on entering a
// terminal state (terminated = true) or after spec.horizon steps. gamma is
// spec.gamma. Reproducible: one std::mt19937_64 seeded with options.seed,
// uniforms built by hand from its outputs, exactly two draws per step (the
// eps coin, then the random action, drawn even when unused) so the streams
// of different eps stay aligned. InvalidArgument if eps is outside [0, 1].
absl::StatusOr<ContinuousDataset> SampleEpisodes(
    const DpExpert& expert, double epsilon, const SamplingOptions& options);

}  // namespace crirl::car_on_hill

#endif  // CRIRL_CORE_ENVS_CAR_ON_HILL_H_
