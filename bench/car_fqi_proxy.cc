// A fast proxy of `crirl experiment car` for screening Car on the Hill
// rewards (docs/results.md, "Car on the Hill with the scaled extension").
//
// FQI's iteration n fits Q_n = r + gamma max_a Q_{n-1} on random transitions
// with extra-trees. Here the same finite-horizon Bellman backup runs on a
// regular 121 x 121 grid over [-1, 1] x [-3, 3] with the actions {-4, +4}
// (successor values interpolated bilinearly, as DpExpert does), with the
// reward under study evaluated on the grid's transitions; the greedy policy
// of Q_n (one-step look-ahead on the actual dynamics) is scored by the true
// discounted return from s0, as the experiment scores FQI. No trees, no
// sampled training set: it shows what the reward asks for, not FQI's
// approximation error. With the true reward it reaches 0.9 x the expert's
// return at n = 10 (FQI: 7-12).
//
// Usage (key=value, any order):
//   car_fqi_proxy eps=0.1 seed=2000 count=1 generalize=scaled-knn alpha=0.5
//                 absorbing=best margin=1 truth=0 curve=0
// runs data sets seed .. seed + count - 1 (20 expert trajectories each,
// the experiment's CR-IRL settings, CarSolveOptions) and prints, per data
// set, the first n at 0.9 x the expert's return (21 = never in 20), the
// return at n = 20 and on how many states of the expert's path from s0 the
// reward prefers the expert's action; curve=1 adds the return at n = 1..20.
// sigma_s / sigma_a / sigma_p are the kNN bandwidths before the generalize
// method (scaled-knn replaces those left at 4; none keeps them).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "core/continuous/absorbing_reward.h"
#include "core/continuous/continuous_crirl.h"
#include "core/envs/car_on_hill.h"
#include "core/eval/car_on_hill_fqi.h"
#include "core/eval/evaluate.h"
#include "core/experiments/experiments.h"
#include "core/steps/generalization.h"

namespace {

using namespace crirl;
namespace coh = crirl::car_on_hill;

constexpr int kNumP = 121, kNumV = 121, kIterations = 20;
constexpr double kActions[2] = {-coh::kMaxAction, coh::kMaxAction};

struct Interpolation {
  int index[4];
  double weight[4];
};

Interpolation Interpolate(const coh::State& s) {
  const double fp = (std::clamp(s.position, -1.0, 1.0) + 1.0) / 2.0 * (kNumP - 1);
  const double fv = (std::clamp(s.velocity, -3.0, 3.0) + 3.0) / 6.0 * (kNumV - 1);
  const int i = std::min(kNumP - 2, static_cast<int>(std::floor(fp)));
  const int j = std::min(kNumV - 2, static_cast<int>(std::floor(fv)));
  const double a = fp - i, b = fv - j;
  return {{i + kNumP * j, i + 1 + kNumP * j, i + kNumP * (j + 1), i + 1 + kNumP * (j + 1)},
          {(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b}};
}

double Value(const Interpolation& w, const std::vector<double>& v) {
  double s = 0.0;
  for (int k = 0; k < 4; ++k) s += w.weight[k] * v[w.index[k]];
  return s;
}

// The reward of both actions from s, and the two transitions.
Vector BothActions(const coh::CarOnHillSpec& spec, const coh::TransitionRewardFunction& reward,
                   const coh::State& s, coh::Transition tr[2]) {
  Matrix states(2, 2), actions(2, 1), next(2, 2);
  for (int k = 0; k < 2; ++k) {
    tr[k] = coh::Step(spec, s, kActions[k]);
    states.row(k) << s.position, s.velocity;
    actions(k, 0) = kActions[k];
    next.row(k) << tr[k].next.position, tr[k].next.velocity;
  }
  absl::StatusOr<Vector> r = reward(states, actions, next);
  if (!r.ok()) {
    std::fprintf(stderr, "reward: %s\n", std::string(r.status().message()).c_str());
    std::exit(1);
  }
  return *r;
}

struct ProxyResult {
  int first_090 = kIterations + 1;
  double final_return = 0.0;
  std::vector<double> returns;
};

ProxyResult Run(const coh::CarOnHillSpec& spec, const coh::TransitionRewardFunction& reward) {
  const int num_nodes = kNumP * kNumV;
  Matrix states(2 * num_nodes, 2), actions(2 * num_nodes, 1), next(2 * num_nodes, 2);
  std::vector<char> terminal(2 * num_nodes);
  std::vector<Interpolation> successor(2 * num_nodes);
  for (int j = 0; j < kNumV; ++j) {
    for (int i = 0; i < kNumP; ++i) {
      const coh::State s{-1.0 + 2.0 * i / (kNumP - 1), -3.0 + 6.0 * j / (kNumV - 1)};
      for (int k = 0; k < 2; ++k) {
        const int x = (i + kNumP * j) * 2 + k;
        const coh::Transition t = coh::Step(spec, s, kActions[k]);
        states.row(x) << s.position, s.velocity;
        actions(x, 0) = kActions[k];
        next.row(x) << t.next.position, t.next.velocity;
        terminal[x] = t.terminal;
        if (!t.terminal) successor[x] = Interpolate(t.next);
      }
    }
  }
  const Vector r = *reward(states, actions, next);
  const double expert_return = std::pow(spec.gamma, 18);  // 19 steps (car_on_hill.h)
  ProxyResult out;
  std::vector<double> v(num_nodes, 0.0), updated(num_nodes);
  for (int n = 1; n <= kIterations; ++n) {
    const std::vector<double> previous = v;  // V_{n-1}
    for (int x = 0; x < num_nodes; ++x) {
      double best = -1e300;
      for (int k = 0; k < 2; ++k) {
        const int y = 2 * x + k;
        best = std::max(best, r(y) + (terminal[y] ? 0.0 : spec.gamma * Value(successor[y], previous)));
      }
      updated[x] = best;
    }
    v = updated;
    // Greedy in Q_n (ties to -4, as GreedyPolicy), scored by the true reward.
    coh::State s = spec.initial_state;
    double ret = 0.0, discount = 1.0;
    for (int t = 0; t < spec.horizon; ++t) {
      coh::Transition tr[2];
      const Vector q = BothActions(spec, reward, s, tr);
      double qa[2];
      for (int k = 0; k < 2; ++k) {
        qa[k] = q(k) + (tr[k].terminal ? 0.0 : spec.gamma * Value(Interpolate(tr[k].next), previous));
      }
      const int k = qa[1] > qa[0] ? 1 : 0;
      ret += discount * tr[k].reward;
      discount *= spec.gamma;
      s = tr[k].next;
      if (tr[k].terminal) break;
    }
    out.returns.push_back(ret);
    if (out.first_090 > kIterations && ret >= 0.9 * expert_return - 1e-12) out.first_090 = n;
  }
  out.final_return = out.returns.back();
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> args = {
      {"eps", "0.1"},     {"seed", "2000"}, {"count", "1"},    {"generalize", "scaled-knn"},
      {"alpha", "0.5"},   {"absorbing", "best"}, {"margin", "1"}, {"truth", "0"},
      {"curve", "0"},     {"sigma_s", "4"}, {"sigma_a", "4"}, {"sigma_p", "4"}};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const size_t eq = a.find('=');
    if (eq == std::string::npos || !args.contains(a.substr(0, eq))) {
      std::fprintf(stderr, "car_fqi_proxy: unknown argument '%s' (key=value: eps, seed, count, "
                           "generalize, alpha, absorbing, margin, truth, curve, sigma_s, sigma_a, "
                           "sigma_p)\n", a.c_str());
      return 2;
    }
    args[a.substr(0, eq)] = a.substr(eq + 1);
  }
  const coh::CarOnHillSpec spec;
  absl::StatusOr<coh::DpExpert> expert = coh::DpExpert::Solve(spec);
  if (!expert.ok()) return 1;
  if (args["truth"] == "1") {
    const ProxyResult p = Run(spec, coh::TrueRewardFunction());
    std::printf("true reward: first_090 %d, return at 20 %.4f\n", p.first_090, p.final_return);
    return 0;
  }
  absl::StatusOr<Generalization> method = ParseGeneralization(args["generalize"]);
  absl::StatusOr<AbsorbingRule> rule = ParseAbsorbingRule(args["absorbing"]);
  if (!method.ok() || !rule.ok()) {
    std::fprintf(stderr, "car_fqi_proxy: bad generalize or absorbing\n");
    return 2;
  }
  eval::CarExperimentOptions o;
  o.generalize = {*method};
  o.knn.penalty.alpha = std::atof(args["alpha"].c_str());
  o.knn.state_bandwidth = std::atof(args["sigma_s"].c_str());
  o.knn.action_bandwidth = std::atof(args["sigma_a"].c_str());
  o.knn.penalty.bandwidth = std::atof(args["sigma_p"].c_str());
  ContinuousCrIrlOptions co = eval::CarSolveOptions(o);
  co.holdout.folds = 0;
  const double eps = std::atof(args["eps"].c_str());
  const uint64_t seed0 = std::strtoull(args["seed"].c_str(), nullptr, 10);
  const int count = std::atoi(args["count"].c_str());
  for (int d = 0; d < count; ++d) {
    absl::StatusOr<ContinuousDataset> data =
        coh::SampleEpisodes(*expert, eps, {.num_episodes = 20, .seed = seed0 + d});
    absl::StatusOr<ContinuousCrIrlResult> cr = SolveContinuous(*data, co);
    if (!cr.ok()) {
      std::fprintf(stderr, "solve: %s\n", std::string(cr.status().message()).c_str());
      return 1;
    }
    absl::StatusOr<std::optional<KnnTerminalRewards>> terminal = AbsorbingTerminalRewards(
        *cr->model, *data, {.rule = *rule, .margin = std::atof(args["margin"].c_str())});
    if (!terminal.ok()) return 1;
    const coh::TransitionRewardFunction reward =
        eval::KnnTransitionReward(*cr->model->WithTerminal(*terminal));
    const ProxyResult p = Run(spec, reward);
    // The expert's path from s0: does the reward prefer the expert's action?
    coh::State s = spec.initial_state;
    int agree = 0, steps = 0;
    for (int t = 0; t < spec.horizon; ++t) {
      coh::Transition tr[2];
      const Vector q = BothActions(spec, reward, s, tr);
      const int k = expert->Action(s) > 0.0 ? 1 : 0;
      agree += q(k) > q(1 - k) ? 1 : 0;
      ++steps;
      s = tr[k].next;
      if (tr[k].terminal) break;
    }
    const KnnRewardOptions& used = cr->model->options();
    std::printf("eps %g seed %llu %s alpha %g: sigma_S %.4g sigma_A %.4g sigma_p %.4g; "
                "first_090 %d, return at 20 %.4f; expert's action preferred on %d / %d\n",
                eps, static_cast<unsigned long long>(seed0 + d), args["generalize"].c_str(),
                o.knn.penalty.alpha, used.state_bandwidth, used.action_bandwidth,
                used.penalty.bandwidth, p.first_090, p.final_return, agree, steps);
    if (args["curve"] == "1") {
      for (size_t n = 0; n < p.returns.size(); ++n) std::printf(" %.3f", p.returns[n]);
      std::printf("\n");
    }
  }
  return 0;
}
