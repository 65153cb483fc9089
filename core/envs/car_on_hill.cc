#include "core/envs/car_on_hill.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"

namespace crirl::car_on_hill {
namespace {

// Portable uniform double in [0, 1) from the top 53 bits of one draw (as in
// finite_mdp.cc: std::*_distribution differ between standard libraries).
double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

double ClipAction(double a) { return std::clamp(a, -kMaxAction, kMaxAction); }

int32_t NumSubsteps(const CarOnHillSpec& spec) {
  // The small slack keeps e.g. 0.1 / 1e-3 = 100.00000000000001 at 100.
  return static_cast<int32_t>(
      std::ceil(spec.time_step / spec.integration_step - 1e-9));
}

// The two bang-bang actions of the DP, in index order (ties -> index 0).
constexpr double kActions[2] = {-kMaxAction, kMaxAction};

// Bilinear interpolation on the regular grid p in [-1, 1] (num_p points) x
// v in [-3, 3] (num_v points): the 4 corner indices (into a column-major
// num_p x num_v array) and weights, which are >= 0 and sum to 1.
struct Interpolation {
  int32_t index[4];
  double weight[4];
};

Interpolation Interpolate(const State& s, int32_t num_p, int32_t num_v) {
  const double dp = 2.0 * kMaxPosition / (num_p - 1);
  const double dv = 2.0 * kMaxVelocity / (num_v - 1);
  const double fp = (s.position + kMaxPosition) / dp;
  const double fv = (s.velocity + kMaxVelocity) / dv;
  const int32_t i = std::clamp(static_cast<int32_t>(std::floor(fp)), 0, num_p - 2);
  const int32_t j = std::clamp(static_cast<int32_t>(std::floor(fv)), 0, num_v - 2);
  const double tp = std::clamp(fp - i, 0.0, 1.0);
  const double tv = std::clamp(fv - j, 0.0, 1.0);
  Interpolation out;
  out.index[0] = i + num_p * j;
  out.index[1] = (i + 1) + num_p * j;
  out.index[2] = i + num_p * (j + 1);
  out.index[3] = (i + 1) + num_p * (j + 1);
  out.weight[0] = (1.0 - tp) * (1.0 - tv);
  out.weight[1] = tp * (1.0 - tv);
  out.weight[2] = (1.0 - tp) * tv;
  out.weight[3] = tp * tv;
  return out;
}

double Evaluate(const Interpolation& w, const double* values) {
  return w.weight[0] * values[w.index[0]] + w.weight[1] * values[w.index[1]] +
         w.weight[2] * values[w.index[2]] + w.weight[3] * values[w.index[3]];
}

}  // namespace

absl::Status CarOnHillSpec::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckPositiveFinite(mass, "mass"));
  if (!(gravity >= 0.0) || !std::isfinite(gravity)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "gravity: ", gravity, " is not a non-negative finite number"));
  }
  CRIRL_RETURN_IF_ERROR(CheckPositiveFinite(time_step, "time_step"));
  if (!(integration_step > 0.0 && integration_step <= time_step)) {
    return absl::InvalidArgumentError(
        absl::StrCat("integration_step: ", integration_step,
                     " is outside (0, time_step = ", time_step, "]"));
  }
  CRIRL_RETURN_IF_ERROR(CheckDiscount(gamma));
  CRIRL_RETURN_IF_ERROR(CheckPositive(horizon, "horizon"));
  if (!std::isfinite(initial_state.position) ||
      !std::isfinite(initial_state.velocity) || IsTerminal(initial_state)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "initial_state: (", initial_state.position, ", ",
        initial_state.velocity,
        ") is not finite or is terminal (|p| > 1 or |v| > 3)"));
  }
  return absl::OkStatus();
}

double Hill(double p) { return p < 0.0 ? p * p + p : p / std::sqrt(1.0 + 5.0 * p * p); }

namespace {

// The two branches of (5.6): p < 0 (the parabola) and p >= 0. Each branch's
// formulas are smooth on the whole line, so an RK4 step may evaluate one
// branch slightly past p = 0 without harm.
enum class Branch { kLeft, kRight };

Branch BranchOf(double p) { return p < 0.0 ? Branch::kLeft : Branch::kRight; }

double SlopeOn(double p, Branch b) {
  if (b == Branch::kLeft) return 2.0 * p + 1.0;
  const double t = 1.0 + 5.0 * p * p;
  return 1.0 / (t * std::sqrt(t));  // (1 + 5 p^2)^{-3/2}
}

double CurvatureOn(double p, Branch b) {
  if (b == Branch::kLeft) return 2.0;
  const double t = 1.0 + 5.0 * p * p;
  return -15.0 * p / (t * t * std::sqrt(t));  // -15 p (1 + 5 p^2)^{-5/2}
}

// Thesis 5.4 on one branch of the hill; `a` already clipped:
// v' = a / (m (1 + H'^2)) - g H' / (1 + H'^2) - v^2 H' H'' / (1 + H'^2).
State DerivativeOn(const CarOnHillSpec& spec, const State& s, double a, Branch b) {
  const double h1 = SlopeOn(s.position, b);
  const double h2 = CurvatureOn(s.position, b);
  const double denom = 1.0 + h1 * h1;
  const double acceleration = a / (spec.mass * denom) - spec.gravity * h1 / denom -
                              s.velocity * s.velocity * h1 * h2 / denom;
  return State{s.velocity, acceleration};
}

// One classical RK4 step of length h with the vector field of branch b.
State Rk4Step(const CarOnHillSpec& spec, const State& x, double a, double h, Branch b) {
  const State k1 = DerivativeOn(spec, x, a, b);
  const State k2 = DerivativeOn(
      spec, {x.position + 0.5 * h * k1.position, x.velocity + 0.5 * h * k1.velocity}, a, b);
  const State k3 = DerivativeOn(
      spec, {x.position + 0.5 * h * k2.position, x.velocity + 0.5 * h * k2.velocity}, a, b);
  const State k4 =
      DerivativeOn(spec, {x.position + h * k3.position, x.velocity + h * k3.velocity}, a, b);
  return State{
      x.position + h / 6.0 * (k1.position + 2.0 * k2.position + 2.0 * k3.position + k4.position),
      x.velocity + h / 6.0 * (k1.velocity + 2.0 * k2.velocity + 2.0 * k3.velocity + k4.velocity)};
}

// One internal step of length h. v' is discontinuous at p = 0 (Hill'' jumps
// from 2 to 0), where plain RK4 is only first-order accurate; so when the
// step ends on the other branch, the crossing time tau is located by
// bisection (on the RK4 step of length tau, first branch's field) and the
// step is split: [0, tau] on the first branch, [tau, h] on the second.
State Substep(const CarOnHillSpec& spec, const State& x, double a, double h) {
  const Branch first = BranchOf(x.position);
  const State y = Rk4Step(spec, x, a, h, first);
  if (!spec.split_at_kink || BranchOf(y.position) == first) return y;
  // Invariant: the step of length lo stays on `first`, of length hi does not.
  double lo = 0.0, hi = h;
  for (int32_t k = 0; k < 64; ++k) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    if (BranchOf(Rk4Step(spec, x, a, mid, first).position) == first) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  const State z = Rk4Step(spec, x, a, hi, first);  // at p = 0, just across
  const Branch second = first == Branch::kLeft ? Branch::kRight : Branch::kLeft;
  return Rk4Step(spec, z, a, h - hi, second);
}

}  // namespace

double HillSlope(double p) { return SlopeOn(p, BranchOf(p)); }

double HillCurvature(double p) { return CurvatureOn(p, BranchOf(p)); }

State Derivative(const CarOnHillSpec& spec, const State& s, double action) {
  return DerivativeOn(spec, s, ClipAction(action), BranchOf(s.position));
}

State Integrate(const CarOnHillSpec& spec, const State& s, double action) {
  const int32_t n = NumSubsteps(spec);
  const double h = spec.time_step / n;
  const double a = ClipAction(action);
  State x = s;
  for (int32_t k = 0; k < n; ++k) x = Substep(spec, x, a, h);
  return x;
}

bool IsTerminal(const State& s) {
  return std::abs(s.position) > kMaxPosition || std::abs(s.velocity) > kMaxVelocity;
}

double Reward(const State& next) {
  // (5.7): -1 if p' < -1 or |v'| > 3; +1 if p' > 1 and |v'| <= 3; else 0.
  if (next.position < -kMaxPosition || std::abs(next.velocity) > kMaxVelocity) {
    return -1.0;
  }
  if (next.position > kMaxPosition) return 1.0;
  return 0.0;
}

Transition Step(const CarOnHillSpec& spec, const State& s, double action) {
  Transition t;
  t.next = Integrate(spec, s, action);
  t.reward = Reward(t.next);
  t.terminal = IsTerminal(t.next);
  return t;
}

absl::Status ExpertOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(num_positions, 2, "num_positions"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(num_velocities, 2, "num_velocities"));
  if (static_cast<int64_t>(num_positions) * num_velocities > 100'000'000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "num_positions: ", num_positions, " x num_velocities: ",
        num_velocities, " exceeds 1e8 grid points"));
  }
  CRIRL_RETURN_IF_ERROR(CheckPositiveFinite(tolerance, "tolerance"));
  CRIRL_RETURN_IF_ERROR(CheckPositive(max_iterations, "max_iterations"));
  return absl::OkStatus();
}

absl::StatusOr<DpExpert> DpExpert::Solve(const CarOnHillSpec& spec,
                                         const ExpertOptions& options) {
  CRIRL_RETURN_IF_ERROR(spec.Validate());
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const int32_t num_p = options.num_positions;
  const int32_t num_v = options.num_velocities;
  const int32_t num_nodes = num_p * num_v;
  const double dp = 2.0 * kMaxPosition / (num_p - 1);
  const double dv = 2.0 * kMaxVelocity / (num_v - 1);

  // The grid model: for node x and action a, either a terminal successor
  // (reward (5.7), no continuation) or a non-terminal one (reward 0) whose
  // value is interpolated from the grid.
  struct GridTransition {
    bool terminal = false;
    double reward = 0.0;
    Interpolation interpolation{};
  };
  std::vector<GridTransition> model(static_cast<size_t>(num_nodes) * 2);
  for (int32_t j = 0; j < num_v; ++j) {
    for (int32_t i = 0; i < num_p; ++i) {
      const State s{-kMaxPosition + i * dp, -kMaxVelocity + j * dv};
      for (int32_t k = 0; k < 2; ++k) {
        const Transition t = Step(spec, s, kActions[k]);
        GridTransition& g = model[static_cast<size_t>(i + num_p * j) * 2 + k];
        g.terminal = t.terminal;
        g.reward = t.reward;
        if (!t.terminal) g.interpolation = Interpolate(t.next, num_p, num_v);
      }
    }
  }

  // Synchronous value iteration V_{k+1}(x) = max_a [r + gamma (1 - done)
  // sum_c w_c V_k(c)]: the interpolation weights are a probability vector,
  // so this is a gamma-contraction in the sup norm (gamma < 1).
  DpExpert expert;
  expert.spec_ = spec;
  expert.options_ = options;
  std::vector<double> v(num_nodes, 0.0), next(num_nodes, 0.0);
  for (int32_t it = 1; it <= options.max_iterations; ++it) {
    double residual = 0.0;
    for (int32_t x = 0; x < num_nodes; ++x) {
      double best = -1e300;
      for (int32_t k = 0; k < 2; ++k) {
        const GridTransition& g = model[static_cast<size_t>(x) * 2 + k];
        const double q =
            g.terminal ? g.reward : g.reward + spec.gamma * Evaluate(g.interpolation, v.data());
        best = std::max(best, q);
      }
      next[x] = best;
      residual = std::max(residual, std::abs(best - v[x]));
    }
    std::swap(v, next);
    expert.iterations_ = it;
    expert.residual_ = residual;
    if (residual < options.tolerance) {
      expert.values_ = Eigen::Map<const Matrix>(v.data(), num_p, num_v);
      return expert;
    }
  }
  return absl::FailedPreconditionError(absl::StrCat(
      "value iteration did not converge within max_iterations = ",
      options.max_iterations, ": last residual ", expert.residual_,
      " >= tolerance ", options.tolerance,
      spec.gamma >= 1.0 ? " (gamma = 1 need not converge)" : ""));
}

double DpExpert::Value(const State& s) const {
  const Interpolation w =
      Interpolate(s, options_.num_positions, options_.num_velocities);
  return Evaluate(w, values_.data());
}

double DpExpert::QValue(const State& s, double action) const {
  const Transition t = Step(spec_, s, action);
  return t.terminal ? t.reward : t.reward + spec_.gamma * Value(t.next);
}

double DpExpert::Action(const State& s) const {
  // Strict '>' keeps -4 (index 0) on ties.
  return QValue(s, kActions[1]) > QValue(s, kActions[0]) ? kActions[1] : kActions[0];
}

absl::Status SamplingOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckPositive(num_episodes, "num_episodes"));
  if (random_action != RandomAction::kUniform &&
      random_action != RandomAction::kExtremes) {
    return absl::InvalidArgumentError(absl::StrCat(
        "random_action: ", static_cast<int>(random_action), " is not a RandomAction"));
  }
  return absl::OkStatus();
}

absl::StatusOr<ContinuousDataset> SampleEpisodes(
    const DpExpert& expert, double epsilon, const SamplingOptions& options) {
  const CarOnHillSpec& spec = expert.spec();
  CRIRL_RETURN_IF_ERROR(spec.Validate());
  CRIRL_RETURN_IF_ERROR(options.Validate());
  if (!(epsilon >= 0.0 && epsilon <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("epsilon: ", epsilon, " is outside [0, 1]"));
  }

  ContinuousDataset dataset;
  dataset.state_dim = 2;
  dataset.action_dim = 1;
  dataset.gamma = spec.gamma;
  dataset.episodes.resize(options.num_episodes);

  std::mt19937_64 rng(options.seed);
  std::vector<State> states;
  std::vector<double> actions, rewards;
  for (ContinuousEpisode& episode : dataset.episodes) {
    states.clear();
    actions.clear();
    rewards.clear();
    State s = spec.initial_state;
    bool terminated = false;
    for (int32_t t = 0; t < spec.horizon; ++t) {
      // Two draws per step, always: the eps coin and the random action.
      const double coin = Uniform01(rng);
      const double u = Uniform01(rng);
      double a;
      if (coin < epsilon) {
        a = options.random_action == RandomAction::kUniform
                ? -kMaxAction + 2.0 * kMaxAction * u
                : (u < 0.5 ? -kMaxAction : kMaxAction);
      } else {
        a = expert.Action(s);
      }
      const Transition step = Step(spec, s, a);
      states.push_back(s);
      actions.push_back(a);
      rewards.push_back(step.reward);
      if (step.terminal) {
        terminated = true;
        break;
      }
      s = step.next;
    }
    const Eigen::Index n = static_cast<Eigen::Index>(states.size());
    episode.states.resize(n, 2);
    episode.actions.resize(n, 1);
    episode.rewards.resize(n);
    for (Eigen::Index t = 0; t < n; ++t) {
      episode.states(t, 0) = states[t].position;
      episode.states(t, 1) = states[t].velocity;
      episode.actions(t, 0) = actions[t];
      episode.rewards(t) = rewards[t];
    }
    episode.terminated = terminated;
  }
  return dataset;
}

}  // namespace crirl::car_on_hill
