// Thesis 5.3: the 1D LQG experiment (Tables 5.2-5.3, Fig. 5.11-5.14), see
// experiments.h.
#include <algorithm>
#include <cmath>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/gaussian_policy.h"
#include "core/continuous/knn_reward.h"
#include "core/envs/lqg.h"
#include "core/eval/evaluate.h"
#include "core/eval/girl.h"
#include "core/eval/policy_gradient.h"
#include "core/experiments/experiment_common.h"
#include "core/experiments/experiments.h"

namespace crirl::eval {

using internal::EpsTag;
using internal::FigId;
using internal::Fmt;
using internal::MeanStd;
using internal::PlusMinus;
using internal::SeriesFrom;

namespace {

struct LqgRewardSet {
  std::vector<std::pair<Method, BatchReward>> rewards;
  std::optional<KnnRewardModel> crirl;  // unpenalised model, for Fig. 5.14
};

}  // namespace

// Closed form: see experiments.h.
BatchReward LqgAdvantageReward(const lqg::LqgSpec& spec, double k, double sigma2) {
  const double A = spec.A(0, 0), B = spec.B(0, 0), q = spec.Q(0, 0), r = spec.R(0, 0);
  const double g = spec.gamma;
  const double m = A + B * k;
  const double P = (q + r * k * k) / (1.0 - g * m * m);
  return [=](ConstMatrixRef s, ConstMatrixRef a) -> absl::StatusOr<Vector> {
    if (s.cols() != 1 || a.cols() != 1 || s.rows() != a.rows()) {
      return absl::InvalidArgumentError("advantage: expects 1D states and actions");
    }
    Vector out(s.rows());
    for (Eigen::Index i = 0; i < s.rows(); ++i) {
      const double x = s(i, 0), u = a(i, 0);
      const double qv = -q * x * x - r * u * u - g * P * (A * x + B * u) * (A * x + B * u);
      const double v = -q * x * x - r * (k * k * x * x + sigma2) -
                       g * P * (m * m * x * x + B * B * sigma2);
      out(i) = qv - v;
    }
    return out;
  };
}

absl::StatusOr<GradientHessianEstimate> LqgGradientHessian(const ContinuousDataset& data,
                                                           const BatchReward& reward, double k,
                                                           double sigma2, bool scale_to_unit) {
  if (data.state_dim != 1 || data.action_dim != 1) {
    return absl::InvalidArgumentError("data: LqgGradientHessian needs 1D states and actions");
  }
  if (data.episodes.empty()) return absl::InvalidArgumentError("data: no episodes");
  const Matrix s = data.StackedStates(), a = data.StackedActions();
  CRIRL_ASSIGN_OR_RETURN(Vector r, reward(s, a));
  if (r.size() != s.rows()) return absl::InvalidArgumentError("reward: wrong number of values");
  if (scale_to_unit) {
    const double lo = r.minCoeff(), hi = r.maxCoeff();
    if (hi > lo) r = (r.array() - lo) / (hi - lo);
  }
  std::vector<double> gs, hs;
  std::vector<ScoredEpisode> scored;
  Eigen::Index row = 0;
  for (const ContinuousEpisode& e : data.episodes) {
    double G = 0.0, h = 0.0, disc = 1.0, gi = 0.0, hi = 0.0;
    ScoredEpisode se{Matrix(e.num_steps(), 1), r.segment(row, e.num_steps())};
    for (Eigen::Index t = 0; t < e.num_steps(); ++t, ++row) {
      const double x = e.states(t, 0), u = e.actions(t, 0);
      se.scores(t, 0) = (u - k * x) * x / sigma2;
      G += se.scores(t, 0);
      h -= x * x / sigma2;
      gi += disc * r(row) * G;
      hi += disc * r(row) * (G * G + h);
      disc *= data.gamma;
    }
    gs.push_back(gi);
    hs.push_back(hi);
    scored.push_back(std::move(se));
  }
  GradientHessianEstimate out;
  if (scored.size() >= 2) {
    CRIRL_ASSIGN_OR_RETURN(GradientEstimate ge,
                           EstimateGradient(scored, data.gamma, GradientEstimator::kGpomdp));
    out.gradient_gpomdp = ge.gradient(0);
    out.gradient_gpomdp_se = ge.standard_error(0);
  }
  MeanStd(gs, &out.gradient, &out.gradient_std);
  MeanStd(hs, &out.hessian, &out.hessian_std);
  return out;
}

namespace {

BatchReward LinearFeatureReward(Vector w, LqgGirlFeatures kind) {
  return [w = std::move(w), kind](ConstMatrixRef s, ConstMatrixRef a) -> absl::StatusOr<Vector> {
    CRIRL_ASSIGN_OR_RETURN(Matrix f, LqgRewardFeatures(s, a, kind));
    return Vector(f * w);
  };
}

// All rewards of Fig. 5.11-5.12 from one expert dataset.
absl::StatusOr<LqgRewardSet> LqgRewards(const lqg::LqgSpec& spec, const ContinuousDataset& data,
                                        double kstar, double sigma2, bool with_baselines,
                                        const KnnRewardOptions& knn) {
  LqgRewardSet set;
  if (with_baselines) {
    set.rewards.emplace_back(Method::kTrueReward, LqgTrueReward(spec));
    set.rewards.emplace_back(Method::kAdvantage, LqgAdvantageReward(spec, kstar, sigma2));
  }
  ContinuousCrIrlOptions co;
  co.covariance = Matrix::Constant(1, 1, sigma2);
  co.knn = knn;
  // The thesis's algorithm and extension (this experiment reproduces 5.3).
  co.generalize.method = Generalization::kNone;
  co.holdout.folds = 0;
  CRIRL_ASSIGN_OR_RETURN(ContinuousCrIrlResult cr, SolveContinuous(data, co));
  set.rewards.emplace_back(Method::kCrIrl, KnnBatchReward(*cr.model));
  KnnRewardOptions plain = knn;
  plain.penalty.enabled = false;
  CRIRL_ASSIGN_OR_RETURN(KnnRewardModel m,
                         KnnRewardModel::Create(cr.model->support_states(),
                                                cr.model->support_actions(), cr.model->rewards(),
                                                plain));
  set.crirl = std::move(m);
  CRIRL_ASSIGN_OR_RETURN(GaussianLinearPolicy pol,
                         GaussianLinearPolicy::Create(Matrix::Constant(1, 1, sigma2), 1));
  CRIRL_ASSIGN_OR_RETURN(Vector theta, FitGaussianLinearPolicy(pol, data));
  const Matrix s = data.StackedStates(), a = data.StackedActions();
  for (auto [method, kind] : {std::pair<Method, LqgGirlFeatures>{Method::kGirlSquare,
                                                                 LqgGirlFeatures::kSquare},
                              {Method::kGirlAbsVal, LqgGirlFeatures::kAbsoluteValue}}) {
    CRIRL_ASSIGN_OR_RETURN(Matrix f, LqgRewardFeatures(s, a, kind));
    CRIRL_ASSIGN_OR_RETURN(GirlResult g, Girl(data, pol, theta, f));
    set.rewards.emplace_back(method, LinearFeatureReward(g.weights, kind));
  }
  return set;
}

}  // namespace

absl::Status LqgExperimentOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(internal::Positive({{"runs", runs}, {"iterations", iterations},
      {"record_every", record_every}, {"expert_episodes", expert_episodes},
      {"table_repeats", table_repeats}, {"sensitivity_runs", sensitivity_runs}}));
  CRIRL_RETURN_IF_ERROR(internal::AllPositive(sigma2, "sigma2"));
  CRIRL_RETURN_IF_ERROR(internal::AllPositive(trajectory_counts, "trajectory_counts"));
  CRIRL_RETURN_IF_ERROR(internal::AllPositive(neighbours, "neighbours"));
  if (sigma2.empty()) return absl::InvalidArgumentError("sigma2: empty");
  return absl::OkStatus();
}

LqgExperimentOptions QuickLqgExperiment() {
  return {.runs = 2,
          .iterations = 300,  // Adam moves k by <= ~0.002 per step: 300 to reach k*
          .record_every = 10,
          .table_repeats = 2,
          .trajectory_counts = {5, 20},
          .neighbours = {1, 50},
          .sensitivity_runs = 1};
}

absl::StatusOr<ExperimentReport> RunLqgExperiment(const LqgExperimentOptions& options,
                                                  const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  CRIRL_ASSIGN_OR_RETURN(const internal::Lqg1D lqg1d, internal::MakeLqg1D());
  const double kstar = lqg1d.kstar;
  ExperimentReport rep;
  rep.name = "lqg";
  rep.notes.push_back(absl::StrFormat(
      "1D LQG (Table 5.1), k* = %.5f; REINFORCE + Adam lr 0.002, 100 episodes/iteration, "
      "k0 = -0.2, %d iterations, %d runs, learner variance = expert variance; %d expert "
      "trajectories; CR-IRL = tr-proj with the penalised kNN extension (k = 2, sigma = 4, "
      "k_p = 5, alpha = 0.5) unless stated; seed %llu",
      kstar, options.iterations, options.runs, options.expert_episodes,
      static_cast<unsigned long long>(options.seed)));
  KnnRewardOptions knn;
  knn.penalty.enabled = true;
  LqgEvaluationOptions eo;
  eo.runs = options.runs;
  eo.record_every = options.record_every;
  eo.seed = options.seed;
  eo.learner.iterations = options.iterations;
  eo.learner.adam_bias_correction = options.adam_bias_correction;

  // Tables 5.2 / 5.3.
  // Rows of the tables, in the thesis's order (its values below follow it).
  const std::vector<Method> rows = {Method::kTrueReward, Method::kAdvantage, Method::kCrIrl,
                                    Method::kGirlAbsVal, Method::kGirlSquare};
  const std::vector<std::vector<std::string>> thesis_grad = {
      {"-0.09203 ± 0.5076", "0.03185 ± 0.08893"},
      {"-0.09356 ± 0.4983", "0.9083 ± 1.467"},
      {"2.822 ± 10.77", "-0.7514 ± 55.45"},
      {"(-2.587 ± 1.422)e-15", "(1.858 ± 6.068)e-14"},
      {"(-1.256 ± 1.534)e-14", "(-2.144 ± 5.232)e-14"}};
  const std::vector<std::vector<std::string>> thesis_hess = {
      {"-3.064 ± 7.262", "-6.371 ± 5.847"},   {"-3.601 ± 6.521", "-223.1 ± 114.4"},
      {"-1854 ± 147.5", "-28702 ± 2586"},     {"3.572 ± 12.33", "-17.25 ± 32.84"},
      {"-0.3941 ± 8.218", "-6.213 ± 4.956"}};
  ExperimentTable grad{"table5_2", "Table 5.2: policy gradient of the recovered rewards at the expert ML parameter",
                       {"reward"}, {}};
  ExperimentTable hess{"table5_3", "Table 5.3: policy Hessian of the recovered rewards at the expert ML parameter",
                       {"reward"}, {}};
  for (double s2 : options.sigma2) {
    grad.header.push_back(absl::StrFormat("ours sigma^2 = %g", s2));
    hess.header.push_back(absl::StrFormat("ours sigma^2 = %g", s2));
  }
  const bool thesis_sigmas =
      options.sigma2 == std::vector<double>{1.0, 0.01};
  if (thesis_sigmas) {
    for (const char* h : {"thesis sigma^2 = 1", "thesis sigma^2 = 0.01"}) {
      grad.header.push_back(h);
      hess.header.push_back(h);
    }
  }
  std::vector<std::vector<std::vector<double>>> gvals(
      rows.size(), std::vector<std::vector<double>>(options.sigma2.size()));
  auto hvals = gvals;
  for (size_t si = 0; si < options.sigma2.size(); ++si) {
    const double s2 = options.sigma2[si];
    for (int32_t rep_i = 0; rep_i < options.table_repeats; ++rep_i) {
      CRIRL_ASSIGN_OR_RETURN(ContinuousDataset d,
                             lqg1d.SampleExpert(s2, options.expert_episodes,
                                                options.seed + 100 + static_cast<uint64_t>(rep_i)));
      CRIRL_ASSIGN_OR_RETURN(LqgRewardSet set, LqgRewards(lqg1d.spec, d, kstar, s2, true, knn));
      // At the expert's ML parameter, the point where CR-IRL and GIRL
      // impose their conditions.
      CRIRL_ASSIGN_OR_RETURN(GaussianLinearPolicy pol,
                             GaussianLinearPolicy::Create(Matrix::Constant(1, 1, s2), 1));
      CRIRL_ASSIGN_OR_RETURN(Vector theta_ml, FitGaussianLinearPolicy(pol, d));
      for (auto& [method, reward] : set.rewards) {
        const size_t idx = static_cast<size_t>(
            std::find(rows.begin(), rows.end(), method) - rows.begin());
        if (idx >= rows.size()) continue;
        CRIRL_ASSIGN_OR_RETURN(GradientHessianEstimate gh,
                               LqgGradientHessian(d, reward, theta_ml(0), s2, true));
        gvals[idx][si].push_back(gh.gradient_gpomdp);
        hvals[idx][si].push_back(gh.hessian);
      }
    }
  }
  for (size_t i = 0; i < rows.size(); ++i) {
    const std::string name(MethodName(rows[i]));
    std::vector<std::string> grow = {name}, hrow = {name};
    for (size_t si = 0; si < options.sigma2.size(); ++si) {
      double m, sd;
      MeanStd(gvals[i][si], &m, &sd);
      grow.push_back(PlusMinus(m, sd));
      rep.checks.emplace_back(absl::StrFormat("table5_2.%s.sigma%g", name, options.sigma2[si]),
                              m);
      MeanStd(hvals[i][si], &m, &sd);
      hrow.push_back(PlusMinus(m, sd));
      rep.checks.emplace_back(absl::StrFormat("table5_3.%s.sigma%g", name, options.sigma2[si]),
                              m);
    }
    if (thesis_sigmas) {
      for (const std::string& t : thesis_grad[i]) grow.push_back(t);
      for (const std::string& t : thesis_hess[i]) hrow.push_back(t);
    }
    grad.rows.push_back(std::move(grow));
    hess.rows.push_back(std::move(hrow));
  }
  rep.tables.push_back(std::move(grad));
  rep.tables.push_back(std::move(hess));
  rep.notes.push_back(absl::StrFormat(
      "Tables 5.2-5.3: mean ± std over %d expert datasets (20 trajectories each) of the "
      "per-dataset estimate at the expert's ML parameter: gradient by G(PO)MDP with the optimal "
      "baseline (the estimator GIRL minimises), Hessian by the likelihood-ratio estimator "
      "without baseline; each reward min-max scaled to [0, 1] over the samples (the thesis "
      "states neither its scaling nor what its ± is).",
      options.table_repeats));

  // Fig. 5.11-5.12 (and the data for 5.13-5.14).
  const size_t nsig = options.sigma2.size();
  double step = 0;
  const double total = static_cast<double>(nsig) * 3.0;
  ExperimentTable final_table{"lqg_final", "LQG: final k and return per method",
                              {"sigma^2", "method", "final k", "|k - k*|", "final return"},
                              {}};
  for (double s2 : options.sigma2) {
    CRIRL_ASSIGN_OR_RETURN(ContinuousDataset d,
                           lqg1d.SampleExpert(s2, options.expert_episodes, options.seed));
    CRIRL_ASSIGN_OR_RETURN(LqgRewardSet set, LqgRewards(lqg1d.spec, d, kstar, s2, true, knn));
    LqgEvaluationOptions e = eo;
    e.learner.policy_variance = s2;
    ExperimentFigure kfig{FigId("fig5_11", "sigma2_", s2),
                          absl::StrFormat("Fig. 5.11 (sigma^2 = %g): 1D-LQG parameter k", s2),
                          "REINFORCE iteration", "k", {},
                          "CR-IRL (20 trajectories) converges closer and faster to k* than the "
                          "original reward, the advantage and GIRL when sigma^2 = 0.01; with "
                          "sigma^2 = 1 its limit deviates significantly from k*."};
    ExperimentFigure jfig{FigId("fig5_12", "sigma2_", s2),
                          absl::StrFormat("Fig. 5.12 (sigma^2 = %g): 1D-LQG average return", s2),
                          "REINFORCE iteration", "expected return (true reward)", {},
                          "The deviation of k with sigma^2 = 1 does not affect the average "
                          "return."};
    kfig.series.push_back(
        internal::Reference("k*", {0.0, static_cast<double>(options.iterations)}, kstar));
    for (auto& [method, reward] : set.rewards) {
      const std::string name(MethodName(method));
      // Every setting the learner runs depend on (the expert data: seed,
      // count and sigma^2; the reward's own settings are fixed here).
      const std::string key = absl::StrFormat(
          "lqg.v1|method=%s|sigma2=%.17g|expert_episodes=%d|data_seed=%llu|runs=%d|seed=%llu|"
          "iterations=%d|episodes=%d|lr=%.17g|adam_bias_correction=%d|record_every=%d",
          name, s2, options.expert_episodes, static_cast<unsigned long long>(options.seed),
          e.runs, static_cast<unsigned long long>(e.seed), e.learner.iterations,
          e.learner.episodes_per_iteration, e.learner.learning_rate,
          e.learner.adam_bias_correction ? 1 : 0, e.record_every);
      std::optional<EvaluationResult> cached;
      if (options.cache != nullptr) cached = options.cache->Load(key);
      if (!cached.has_value()) {
        CRIRL_ASSIGN_OR_RETURN(
            cached, EvaluateLqgReward(lqg1d.spec, reward, e,
                                      SubProgress(progress, step / total, (step + 0.2) / total)));
        if (options.cache != nullptr) CRIRL_RETURN_IF_ERROR(options.cache->Store(key, *cached));
      }
      const EvaluationResult& r = *cached;
      kfig.series.push_back(SeriesFrom(name, r, "k"));
      jfig.series.push_back(SeriesFrom(name, r, "return"));
      const Series& ks = kfig.series.back();
      const double kf = ks.mean.back();
      const double jf = jfig.series.back().mean.back();
      rep.checks.emplace_back(absl::StrFormat("%s.%s.final_k", kfig.id, name), kf);
      rep.checks.emplace_back(absl::StrFormat("%s.%s.final_gain_error", kfig.id, name),
                              r.Find("gain_error")->summary.mean(
                                  r.Find("gain_error")->summary.mean.size() - 1));
      rep.checks.emplace_back(absl::StrFormat("%s.%s.final_return", jfig.id, name), jf);
      final_table.rows.push_back(
          {EpsTag(s2), name, Fmt(kf), Fmt(std::abs(kf - kstar)), Fmt(jf)});
      if (rep.seeds.empty()) rep.seeds = r.seeds;
      if (method == Method::kTrueReward) {
        rep.checks.emplace_back(absl::StrFormat("%s.optimal_return", jfig.id),
                                *r.Reference("optimal_return"));
      }
    }
    rep.figures.push_back(std::move(kfig));
    rep.figures.push_back(std::move(jfig));
    step += 1.0;

    // Fig. 5.13: final k / return vs the number of trajectories.
    ExperimentFigure kn{FigId("fig5_13k", "sigma2_", s2),
                        absl::StrFormat("Fig. 5.13 (sigma^2 = %g): final k vs trajectories", s2),
                        "expert trajectories", "k", {},
                        "CR-IRL is less sensitive to the number of trajectories than GIRL (it "
                        "penalises regions the expert did not visit)."};
    ExperimentFigure jn{FigId("fig5_13j", "sigma2_", s2),
                        absl::StrFormat("Fig. 5.13 (sigma^2 = %g): final return vs trajectories",
                                        s2),
                        "expert trajectories", "expected return", {}, "See above."};
    LqgEvaluationOptions es = e;
    es.runs = options.sensitivity_runs;
    es.record_every = options.iterations;
    std::vector<Series> ks_series, js_series;
    for (int32_t count : options.trajectory_counts) {
      CRIRL_ASSIGN_OR_RETURN(ContinuousDataset dc,
                             lqg1d.SampleExpert(s2, count, options.seed + 1000));
      CRIRL_ASSIGN_OR_RETURN(LqgRewardSet sc_set,
                             LqgRewards(lqg1d.spec, dc, kstar, s2, false, knn));
      for (size_t m = 0; m < sc_set.rewards.size(); ++m) {
        if (ks_series.size() <= m) {
          const std::string name(MethodName(sc_set.rewards[m].first));
          ks_series.push_back(Series{name, {}, {}, {}, {}});
          js_series.push_back(Series{name, {}, {}, {}, {}});
        }
        CRIRL_ASSIGN_OR_RETURN(EvaluationResult r,
                               EvaluateLqgReward(lqg1d.spec, sc_set.rewards[m].second, es));
        for (auto [metric, series] : {std::pair<const char*, Series*>{"k", &ks_series[m]},
                                      {"return", &js_series[m]}}) {
          const MetricCurves* mc = r.Find(metric);
          const Eigen::Index last = mc->summary.mean.size() - 1;
          series->x.push_back(count);
          series->mean.push_back(mc->summary.mean(last));
          series->lower.push_back(mc->summary.lower(last));
          series->upper.push_back(mc->summary.upper(last));
        }
        rep.checks.emplace_back(
            absl::StrFormat("%s.%s.n%d", kn.id, MethodName(sc_set.rewards[m].first), count),
            ks_series[m].mean.back());
      }
    }
    kn.series = std::move(ks_series);
    jn.series = std::move(js_series);
    rep.figures.push_back(std::move(kn));
    rep.figures.push_back(std::move(jn));
    step += 1.0;

    // Fig. 5.14: neighbours, with (solid) and without (dashed) penalty.
    ExperimentFigure nf{FigId("fig5_14", "sigma2_", s2),
                        absl::StrFormat("Fig. 5.14 (sigma^2 = %g): k vs iteration for kNN "
                                        "neighbours, penalised (solid) / not (dashed)",
                                        s2),
                        "REINFORCE iteration", "k", {},
                        "Without penalisation convergence is slow with high variance; with it the "
                        "curve converges faster to k*; the number of neighbours matters little "
                        "when penalising."};
    LqgEvaluationOptions en = e;
    en.runs = options.sensitivity_runs;
    for (bool pen : {true, false}) {
      for (int32_t nn : options.neighbours) {
        KnnRewardOptions ko = knn;
        ko.num_neighbors = nn;
        ko.penalty.enabled = pen;
        CRIRL_ASSIGN_OR_RETURN(
            KnnRewardModel model,
            KnnRewardModel::Create(set.crirl->support_states(), set.crirl->support_actions(),
                                   set.crirl->rewards(), ko));
        CRIRL_ASSIGN_OR_RETURN(EvaluationResult r,
                               EvaluateLqgReward(lqg1d.spec, KnnBatchReward(model), en));
        Series s = SeriesFrom(absl::StrFormat("%dNN%s", nn, pen ? " pen" : ""), r, "k");
        s.dashed = !pen;
        rep.checks.emplace_back(absl::StrFormat("%s.%dNN.%s.final_gain_error", nf.id, nn,
                                                pen ? "pen" : "nopen"),
                                r.Find("gain_error")->summary.mean(
                                    r.Find("gain_error")->summary.mean.size() - 1));
        nf.series.push_back(std::move(s));
      }
    }
    rep.figures.push_back(std::move(nf));
    step += 1.0;
  }
  rep.tables.push_back(std::move(final_table));
  return rep;
}


}  // namespace crirl::eval
