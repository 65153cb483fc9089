// Thesis 5.4: the Car on the Hill experiment (Fig. 5.20-5.21), see
// experiments.h.
#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/base/status_macros.h"
#include "core/continuous/absorbing_reward.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/gaussian_policy.h"
#include "core/envs/car_on_hill.h"
#include "core/eval/evaluate.h"
#include "core/experiments/experiment_common.h"
#include "core/experiments/experiments.h"
#include "core/steps/generalization.h"

namespace crirl::eval {

using internal::EpsTag;
using internal::FigId;
using internal::Fmt;
using internal::SeriesFrom;

namespace {

// The BC policy's deterministic rollout from s0: a = clip(mean(s)) of the ML
// Gaussian policy (K s for the linear one, w^T phi(s) for the RBF one, eq.
// 5.8), scored by the true return.
struct Rollout {
  ContinuousEpisode episode;
  double discounted_return = 0.0;
  bool reached_goal = false;
};

Rollout RolloutMean(const car_on_hill::CarOnHillSpec& spec,
                    const std::function<double(const Vector&)>& mean) {
  Rollout out;
  car_on_hill::State s = spec.initial_state;
  std::vector<double> ps, vs, as, rs;
  double disc = 1.0;
  Vector state(2);
  for (int32_t t = 0; t < spec.horizon; ++t) {
    state << s.position, s.velocity;
    double a = mean(state);
    a = std::clamp(a, -car_on_hill::kMaxAction, car_on_hill::kMaxAction);
    const car_on_hill::Transition tr = car_on_hill::Step(spec, s, a);
    ps.push_back(s.position);
    vs.push_back(s.velocity);
    as.push_back(a);
    rs.push_back(tr.reward);
    out.discounted_return += disc * tr.reward;
    disc *= spec.gamma;
    s = tr.next;
    if (tr.terminal) {
      out.reached_goal = tr.reward > 0.0;
      out.episode.terminated = true;
      break;
    }
  }
  const Eigen::Index n = static_cast<Eigen::Index>(ps.size());
  out.episode.states.resize(n, 2);
  out.episode.actions.resize(n, 1);
  out.episode.rewards.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    out.episode.states(i, 0) = ps[static_cast<size_t>(i)];
    out.episode.states(i, 1) = vs[static_cast<size_t>(i)];
    out.episode.actions(i, 0) = as[static_cast<size_t>(i)];
    out.episode.rewards(i) = rs[static_cast<size_t>(i)];
  }
  return out;
}

Series TrajectorySeries(const std::string& label, const ContinuousEpisode& e, bool dashed) {
  Series s;
  s.label = label;
  s.dashed = dashed;
  for (Eigen::Index t = 0; t < e.num_steps(); ++t) {
    s.x.push_back(e.states(t, 0));
    s.mean.push_back(e.states(t, 1));
  }
  s.lower = s.mean;
  s.upper = s.mean;
  return s;
}

}  // namespace

absl::Status CarExperimentOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(internal::Positive({{"runs", runs}, {"expert_episodes", expert_episodes},
      {"fqi_iterations", fqi_iterations}, {"random_episodes", random_episodes},
      {"num_trees", num_trees}}));
  if (expert_grid < 2) return absl::InvalidArgumentError("expert_grid: must be >= 2");
  for (double e : eps) {
    if (!(e >= 0.0 && e <= 1.0)) return absl::InvalidArgumentError("eps: values must be in [0, 1]");
  }
  if (eps.empty()) return absl::InvalidArgumentError("eps: empty");
  CRIRL_RETURN_IF_ERROR(internal::Positive({{"rbf_centres_per_dim", rbf_centres_per_dim}}));
  if (!(rbf_width > 0.0) || !std::isfinite(rbf_width)) {
    return absl::InvalidArgumentError("rbf_width: must be finite and > 0");
  }
  if (!(rbf_variance > 0.0) || !std::isfinite(rbf_variance)) {
    return absl::InvalidArgumentError("rbf_variance: must be finite and > 0");
  }
  if (!(rbf_bc_ridge >= 0.0) || !std::isfinite(rbf_bc_ridge)) {
    return absl::InvalidArgumentError("rbf_bc_ridge: must be finite and >= 0");
  }
  CRIRL_RETURN_IF_ERROR(knn.Validate());
  if (generalize.empty()) return absl::InvalidArgumentError("generalize: empty");
  if (absorbing.empty()) return absl::InvalidArgumentError("absorbing: empty");
  CRIRL_RETURN_IF_ERROR(AbsorbingRewardOptions{.margin = absorbing_margin}.Validate());
  return absl::OkStatus();
}

ContinuousCrIrlOptions CarSolveOptions(const CarExperimentOptions& options) {
  ContinuousCrIrlOptions co;
  co.covariance = Matrix::Identity(1, 1);
  if (options.policy == ContinuousPolicyModel::kGaussianRbf) {
    co.policy = ContinuousPolicyModel::kGaussianRbf;
    co.covariance = Matrix::Constant(1, 1, options.rbf_variance);
    co.rbf.centres_per_dim = options.rbf_centres_per_dim;
    co.rbf.lower = Eigen::Vector2d(-4.0, -3.0);
    co.rbf.upper = Eigen::Vector2d(4.0, 3.0);
    co.rbf.width = options.rbf_width;
    co.bc_ridge = options.rbf_bc_ridge;
  }
  co.knn = options.knn;
  if (!options.generalize.empty()) co.generalize.method = options.generalize.front();
  co.absorbing.rule = AbsorbingRule::kNone;  // the experiment applies each rule itself
  return co;
}

CarExperimentOptions QuickCarExperiment() {
  return {.runs = 2, .fqi_iterations = 15, .random_episodes = 400, .num_trees = 20,
          .expert_grid = 101};
}

absl::StatusOr<ExperimentReport> RunCarExperiment(const CarExperimentOptions& options,
                                                  const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const car_on_hill::CarOnHillSpec spec;
  car_on_hill::ExpertOptions xo;
  xo.num_positions = options.expert_grid;
  xo.num_velocities = options.expert_grid;
  CRIRL_ASSIGN_OR_RETURN(car_on_hill::DpExpert expert, car_on_hill::DpExpert::Solve(spec, xo));
  ExperimentReport rep;
  rep.name = "car";
  const bool rbf = options.policy == ContinuousPolicyModel::kGaussianRbf;
  const std::string policy_text =
      rbf ? absl::StrFormat("the Gaussian RBF policy of eq. (5.8), %d x %d centres on [-4, 4] x "
                            "[-3, 3], delta %g, sigma^2 %g, BC ridge %g (as the thesis)",
                            options.rbf_centres_per_dim, options.rbf_centres_per_dim,
                            options.rbf_width, options.rbf_variance, options.rbf_bc_ridge)
          : std::string("the linear Gaussian policy a ~ N(K s, 1) (the thesis uses RBF "
                        "features, 5.8)");
  rep.notes.push_back(absl::StrFormat(
      "FQI with extra-trees (%d trees, min split 5, min leaf 2), %d iterations, %d random "
      "episodes from s0, %d runs; expert = grid DP (%d^2), %d expert trajectories; CR-IRL with "
      "%s and the %s kNN extension over (s, a) (k = %d, sigma_S = %g, sigma_A = %g%s; generalize "
      "method(s) %s, where scaled-knn replaces the bandwidths left at 4 by the data's, listed "
      "per eps below); absorbing-state rule(s): %s, margin %g (core/absorbing_reward.h); BC = "
      "mean action of the same ML policy, clipped to [-4, 4].",
      options.num_trees, options.fqi_iterations, options.random_episodes, options.runs,
      options.expert_grid, options.expert_episodes, policy_text,
      options.knn.penalty.enabled ? "penalised (5.3.3)" : "unpenalised",
      options.knn.num_neighbors, options.knn.state_bandwidth, options.knn.action_bandwidth,
      options.knn.penalty.enabled
          ? absl::StrFormat("; alpha %g, density over %d neighbours, sigma_p %g",
                            options.knn.penalty.alpha, options.knn.penalty.num_neighbors,
                            options.knn.penalty.bandwidth)
          : std::string(),
      absl::StrJoin(options.generalize, ", ",
                    [](std::string* out, Generalization g) {
                      out->append(GeneralizationName(g));
                    }),
      absl::StrJoin(options.absorbing, ", ", [](std::string* out, AbsorbingRule r) {
        out->append(AbsorbingRuleName(r));
      }),
      options.absorbing_margin));
  CarEvaluationOptions eo;
  eo.runs = options.runs;
  eo.seed = options.seed;
  eo.fqi.num_random_episodes = options.random_episodes;
  eo.fqi.fqi.iterations = options.fqi_iterations;
  eo.fqi.fqi.trees.num_trees = options.num_trees;
  std::vector<double> xs;
  for (int32_t i = 1; i <= options.fqi_iterations; ++i) xs.push_back(i);

  // The true reward's curve does not depend on eps: compute it once (or not
  // at all: options.true_reward = false).
  const double start = options.true_reward ? 0.25 : 0.0;
  CarEvaluationResult truth;
  if (options.true_reward) {
    CRIRL_ASSIGN_OR_RETURN(truth, EvaluateCarReward(spec, car_on_hill::TrueRewardFunction(), eo,
                                                    SubProgress(progress, 0.0, start)));
  }
  ExperimentTable table{"car_final", "Car on the Hill: return from s0 per method",
                        {"eps", "method", "final FQI return", "reached +1", "steps"},
                        {}};
  const double nsteps = static_cast<double>(options.eps.size());
  double step = 0.0;
  for (double eps : options.eps) {
    car_on_hill::SamplingOptions so;
    so.num_episodes = options.expert_episodes;
    so.seed = options.seed;
    CRIRL_ASSIGN_OR_RETURN(ContinuousDataset data, car_on_hill::SampleEpisodes(expert, eps, so));
    ContinuousCrIrlOptions co = CarSolveOptions(options);
    // One solve per generalize method, one FQI evaluation per absorbing-state
    // rule on each solve.
    struct Variant {
      std::string label;
      CarEvaluationResult result;
    };
    std::vector<Variant> variants;
    std::optional<ContinuousCrIrlResult> first_solve;
    const double nvariants =
        static_cast<double>(options.generalize.size() * options.absorbing.size());
    for (size_t g = 0; g < options.generalize.size(); ++g) {
      const Generalization method = options.generalize[g];
      const std::string method_name(GeneralizationName(method));
      co.generalize.method = method;
      CRIRL_ASSIGN_OR_RETURN(ContinuousCrIrlResult cr, SolveContinuous(data, co));
      const KnnRewardOptions& used = cr.model->options();
      rep.notes.push_back(absl::StrFormat(
          "eps %g, generalize %s: %d samples, %d policy parameters, policy rank %d, ECO-Q "
          "dimension %d, ECO-R dimension %d; extension sigma_S %.4g, sigma_A %.4g, sigma_p %.4g; "
          "recovered reward over D in [%.4g, %.4g]%s",
          eps, method_name, static_cast<int>(cr.summary.num_steps), cr.summary.num_params,
          cr.summary.eco_q.policy_rank, cr.summary.eco_q.dimension, cr.summary.eco_r.dimension,
          used.state_bandwidth, used.action_bandwidth, used.penalty.bandwidth,
          cr.model->reward_min(), cr.model->reward_max(),
          cr.summary.holdout.has_value()
              ? absl::StrCat("; held-out diagnostic: ", cr.summary.holdout->verdict)
              : std::string()));
      for (size_t v = 0; v < options.absorbing.size(); ++v) {
        const AbsorbingRule rule = options.absorbing[v];
        const std::string rule_name(AbsorbingRuleName(rule));
        CRIRL_ASSIGN_OR_RETURN(std::optional<KnnTerminalRewards> terminal,
                               AbsorbingTerminalRewards(*cr.model, data,
                                                        {.rule = rule,
                                                         .margin = options.absorbing_margin}));
        if (terminal.has_value()) {
          rep.notes.push_back(absl::StrFormat(
              "eps %g, generalize %s, rule %s: continuing offset %.6g, absorbing %s%.6g, other "
              "terminal %s",
              eps, method_name, rule_name, terminal->continuing_offset,
              terminal->absorbing_replaces_pair_reward ? "= " : "R + offset + ",
              terminal->absorbing_constant,
              terminal->other_terminal_constant.has_value()
                  ? absl::StrFormat("R + offset + %.6g", *terminal->other_terminal_constant)
                  : std::string("R + offset")));
        }
        CRIRL_ASSIGN_OR_RETURN(KnnRewardModel model, cr.model->WithTerminal(terminal));
        const double done = static_cast<double>(g * options.absorbing.size() + v);
        const double lo = start + (1.0 - start) * (step + done / nvariants) / nsteps;
        const double hi = start + (1.0 - start) * (step + (done + 1) / nvariants) / nsteps;
        CRIRL_ASSIGN_OR_RETURN(CarEvaluationResult r,
                               EvaluateCarReward(spec, KnnTransitionReward(std::move(model)), eo,
                                                 SubProgress(progress, lo, hi)));
        const bool many_methods = options.generalize.size() > 1;
        const bool many_rules = options.absorbing.size() > 1;
        std::string label = "CR-IRL";
        if (many_methods && many_rules) {
          label = absl::StrCat("CR-IRL (", method_name, ", ", rule_name, ")");
        } else if (many_methods) {
          label = absl::StrCat("CR-IRL (", method_name, ")");
        } else if (many_rules) {
          label = absl::StrCat("CR-IRL (", rule_name, ")");
        }
        variants.push_back({std::move(label), std::move(r)});
      }
      if (!first_solve.has_value()) first_solve = std::move(cr);
    }
    const ContinuousCrIrlResult& cr = *first_solve;
    // BC: the ML policy CR-IRL used (its theta is the closed-form fit, B.7).
    Rollout bc;
    if (rbf) {
      const GaussianRbfPolicy& pol = *cr.rbf_policy;
      const Vector w = cr.theta;
      bc = RolloutMean(spec, [&](const Vector& s) { return pol.Mean(w, s); });
    } else {
      CRIRL_ASSIGN_OR_RETURN(GaussianLinearPolicy pol,
                             GaussianLinearPolicy::Create(Matrix::Identity(1, 1), 2));
      CRIRL_ASSIGN_OR_RETURN(Vector theta, FitGaussianLinearPolicy(pol, data));
      // vec(K), action_dim 1.
      bc = RolloutMean(spec, [&](const Vector& s) { return theta(0) * s(0) + theta(1) * s(1); });
    }
    // The DP expert's own greedy rollout (deterministic) for reference.
    car_on_hill::SamplingOptions one;
    one.num_episodes = 1;
    CRIRL_ASSIGN_OR_RETURN(ContinuousDataset opt, car_on_hill::SampleEpisodes(expert, 0.0, one));
    const double expert_return = DiscountedReturn(opt.episodes[0], spec.gamma);

    ExperimentFigure fig{FigId("fig5_20", "eps", eps),
                         absl::StrFormat("Fig. 5.20 (eps = %g): Car on the Hill return from s0", eps),
                         "FQI iteration", "discounted return (true reward)", {},
                         "FQI converges faster to the optimal policy with the CR-IRL reward than "
                         "with the original reward, regardless of eps."};
    if (options.true_reward) {
      fig.series.push_back(SeriesFrom("true reward", truth.curves, "initial_return"));
    }
    for (const Variant& v : variants) {
      fig.series.push_back(SeriesFrom(v.label, v.result.curves, "initial_return"));
    }
    fig.series.push_back(internal::Reference("BC", xs, bc.discounted_return));
    fig.series.push_back(internal::Reference("expert (DP)", xs, expert_return));
    rep.figures.push_back(fig);

    ExperimentFigure traj{FigId("fig5_21", "eps", eps),
                          absl::StrFormat("Fig. 5.21 (eps = %g): trajectories in (p, v)", eps),
                          "position p", "velocity v", {},
                          "With eps = 0 the trajectories almost overlap; noisy expert "
                          "trajectories may fail; BC reaches +1 but not optimally; the CR-IRL "
                          "FQI policy reaches +1 in almost the minimum number of steps."};
    for (size_t i = 0; i < std::min<size_t>(3, data.episodes.size()); ++i) {
      traj.series.push_back(TrajectorySeries(absl::StrCat("expert ", i + 1), data.episodes[i], true));
    }
    traj.series.push_back(TrajectorySeries("BC", bc.episode, false));
    for (const Variant& v : variants) {
      traj.series.push_back(TrajectorySeries(absl::StrCat(v.label, " + FQI"),
                                             v.result.trajectories[0], false));
    }
    rep.figures.push_back(std::move(traj));

    const std::string id = fig.id;
    const auto final_of = [](const CarEvaluationResult& r) {
      const Vector& m = r.curves.Find("initial_return")->summary.mean;
      return m(m.size() - 1);
    };
    const auto goal_of = [](const ContinuousEpisode& e) {
      return e.rewards.size() > 0 && e.rewards(e.rewards.size() - 1) > 0.0;
    };
    if (options.true_reward) {
      const ContinuousEpisode& te = truth.trajectories[0];
      table.rows.push_back({EpsTag(eps), "true reward", Fmt(final_of(truth)),
                            goal_of(te) ? "yes" : "no", std::to_string(te.num_steps())});
      rep.checks.emplace_back(id + ".true reward.final_return", final_of(truth));
    }
    for (const Variant& v : variants) {
      const ContinuousEpisode& ce = v.result.trajectories[0];
      table.rows.push_back({EpsTag(eps), v.label, Fmt(final_of(v.result)),
                            goal_of(ce) ? "yes" : "no", std::to_string(ce.num_steps())});
      rep.checks.emplace_back(absl::StrCat(id, ".", v.label, ".final_return"),
                              final_of(v.result));
      rep.checks.emplace_back(absl::StrCat(id, ".", v.label, ".reached_goal"),
                              goal_of(ce) ? 1.0 : 0.0);
      rep.checks.emplace_back(absl::StrCat(id, ".", v.label, ".steps"),
                              static_cast<double>(ce.num_steps()));
    }
    table.rows.push_back({EpsTag(eps), "BC", Fmt(bc.discounted_return),
                          bc.reached_goal ? "yes" : "no", std::to_string(bc.episode.num_steps())});
    table.rows.push_back({EpsTag(eps), "expert (DP)", Fmt(expert_return), "yes",
                          std::to_string(opt.episodes[0].num_steps())});
    rep.checks.emplace_back(id + ".BC.final_return", bc.discounted_return);
    rep.checks.emplace_back(id + ".BC.reached_goal", bc.reached_goal ? 1.0 : 0.0);
    rep.checks.emplace_back(id + ".policy_rank", cr.summary.eco_q.policy_rank);
    rep.checks.emplace_back(id + ".expert_return", expert_return);
    // Learning speed on the run-mean curve: the first FQI iteration within
    // 1e-9 of the expert's return ("first_optimal") and the first at 0.9 x
    // it ("first_090"; never = iterations + 1); and how many runs are at
    // 0.9 x it at the last iteration ("final_runs_090", a fraction).
    std::vector<std::pair<std::string, const CarEvaluationResult*>> speed;
    if (options.true_reward) speed.emplace_back("true reward", &truth);
    for (const Variant& v : variants) speed.emplace_back(v.label, &v.result);
    for (const auto& [name, r] : speed) {
      const MetricCurves& curves = *r->curves.Find("initial_return");
      const Vector& m = curves.summary.mean;
      double first = options.fqi_iterations + 1.0, first90 = options.fqi_iterations + 1.0;
      for (Eigen::Index i = m.size() - 1; i >= 0; --i) {
        if (m(i) >= expert_return - 1e-9) first = static_cast<double>(i + 1);
      }
      for (Eigen::Index i = 0; i < m.size(); ++i) {
        if (m(i) >= 0.9 * expert_return - 1e-12) {
          first90 = static_cast<double>(i + 1);
          break;
        }
      }
      double at_end = 0.0;
      for (const Vector& run : curves.runs) {
        at_end += run(run.size() - 1) >= 0.9 * expert_return - 1e-12 ? 1.0 : 0.0;
      }
      rep.checks.emplace_back(absl::StrCat(id, ".", name, ".first_optimal"), first);
      rep.checks.emplace_back(absl::StrCat(id, ".", name, ".first_090"), first90);
      rep.checks.emplace_back(absl::StrCat(id, ".", name, ".final_runs_090"),
                              at_end / static_cast<double>(curves.runs.size()));
    }
    if (rep.seeds.empty()) rep.seeds = variants.front().result.curves.seeds;
    step += 1.0;
  }
  rep.tables.push_back(std::move(table));
  return rep;
}

}  // namespace crirl::eval
