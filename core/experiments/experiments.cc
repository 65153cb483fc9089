#include "core/experiments/experiments.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/baselines/lpal.h"
#include "core/baselines/maxent_irl.h"
#include "core/baselines/pair_features.h"
#include "core/baselines/pvf.h"
#include "core/baselines/transition_model.h"
#include "core/behavioral_cloning.h"
#include "core/eco_q.h"
#include "core/eco_r.h"
#include "core/policy_hessian.h"
#include "core/visited_pairs.h"
#include "core/boltzmann_policy.h"
#include "core/continuous_crirl.h"
#include "core/crirl.h"
#include "core/envs/car_on_hill.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/eval/evaluate.h"
#include "core/eval/girl.h"
#include "core/eval/metrics.h"
#include "core/eval/policy_gradient.h"
#include "core/finite_mdp.h"
#include "core/gaussian_policy.h"
#include "core/knn_reward.h"
#include "core/status_macros.h"

namespace crirl::eval {
namespace {

absl::Status Positive(int32_t v, const char* name) {
  if (v < 1) return absl::InvalidArgumentError(absl::StrCat(name, ": must be >= 1, got ", v));
  return absl::OkStatus();
}

template <typename T>
absl::Status AllPositive(const std::vector<T>& v, const char* name) {
  for (T x : v) {
    if (!(x > 0)) return absl::InvalidArgumentError(absl::StrCat(name, ": values must be > 0"));
  }
  return absl::OkStatus();
}

std::string EpsTag(double eps) { return absl::StrFormat("%g", eps); }

// "fig5_3_eps0.1" style ids: dots are fine in file names.
std::string FigId(const char* stem, const char* var, double v) {
  return absl::StrCat(stem, "_", var, EpsTag(v));
}

Series SeriesFrom(const std::string& label, const EvaluationResult& r, const std::string& metric) {
  Series s;
  s.label = label;
  const MetricCurves* m = r.Find(metric);
  for (int32_t it : r.iterations) s.x.push_back(it);
  if (m == nullptr) return s;
  for (Eigen::Index i = 0; i < m->summary.mean.size(); ++i) {
    s.mean.push_back(m->summary.mean(i));
    s.lower.push_back(m->summary.lower(i));
    s.upper.push_back(m->summary.upper(i));
  }
  // A one-point result (a fixed policy) is drawn as a flat line.
  return s;
}

// Stretch a one-point series over `x` (a policy producer has no curve).
Series Flat(Series s, const std::vector<double>& x) {
  if (s.mean.size() != 1) return s;
  const double m = s.mean[0], lo = s.lower[0], hi = s.upper[0];
  s.x = x;
  s.mean.assign(x.size(), m);
  s.lower.assign(x.size(), lo);
  s.upper.assign(x.size(), hi);
  return s;
}

// Mean over runs of the first iteration reaching the speed fraction (runs
// that never reach it count as `never`).
double MeanSpeed(const EvaluationResult& r, double never) {
  if (r.speed.empty()) return never;
  double sum = 0.0;
  for (const LearningSpeed& s : r.speed) sum += s.iteration ? *s.iteration : never;
  return sum / static_cast<double>(r.speed.size());
}

std::string Fmt(double v) { return absl::StrFormat("%.4g", v); }
std::string PlusMinus(double m, double s) { return absl::StrFormat("%.4g ± %.4g", m, s); }

void MeanStd(const std::vector<double>& v, double* mean, double* sd) {
  double m = 0.0;
  for (double x : v) m += x;
  m /= std::max<size_t>(1, v.size());
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  *mean = m;
  *sd = v.size() > 1 ? std::sqrt(s / static_cast<double>(v.size() - 1)) : 0.0;
}

// ---------------------------------------------------------------------------
// Taxi.

// What a method produces from the expert data: a reward table (evaluated by
// REINFORCE) or a policy (evaluated as it is).
struct FiniteProduct {
  std::optional<Matrix> reward;
  std::optional<Matrix> policy;
};

struct TaxiInput {
  const taxi::Expert* expert;
  const FiniteDataset* data;
  EcoRMode eco_r;
};

struct FiniteProducer {
  std::string name;
  bool depends_on_eco_r;  // re-run for the model-based figures
  std::function<absl::StatusOr<FiniteProduct>(const TaxiInput&)> produce;
};

// The expert's advantage A^piE(s, a) = Q^piE(s, a) - V^piE(s) on the true
// reward (thesis 5.2: "the expert's advantage function").
absl::StatusOr<FiniteProduct> TaxiAdvantage(const TaxiInput& in) {
  CRIRL_ASSIGN_OR_RETURN(PolicyEvaluation pe,
                         EvaluatePolicy(in.expert->mdp, in.expert->mdp.reward, in.expert->policy));
  Matrix a = pe.q.colwise() - pe.v;
  return FiniteProduct{std::move(a), std::nullopt};
}

absl::StatusOr<FiniteProduct> TaxiCrIrl(const TaxiInput& in) {
  CrIrlOptions o;
  o.eps = in.expert->eps;
  o.eco_r.mode = in.eco_r;
  o.completion.absorbing_state = taxi::kAbsorbingState;
  CRIRL_ASSIGN_OR_RETURN(CrIrlResult r, SolveFinite(*in.data, &in.expert->features, o));
  if (!r.table.has_value()) return absl::InternalError("CR-IRL returned no table");
  return FiniteProduct{std::move(*r.table), std::nullopt};
}

absl::StatusOr<FiniteProduct> TaxiBc(const TaxiInput& in) {
  CRIRL_ASSIGN_OR_RETURN(
      BoltzmannPolicy policy,
      BoltzmannPolicy::Create(in.expert->features, taxi::kNumActions, in.expert->eps));
  CRIRL_ASSIGN_OR_RETURN(BcResult bc, FitBoltzmann(policy, SamplesFromDataset(*in.data)));
  return FiniteProduct{std::nullopt, policy.ProbabilityTable(bc.theta)};
}

// ECO-R features over all pairs (zero off D) and the model estimated from
// the data (5.2), the inputs of ME-IRL and LPAL (thesis 5.2.1: "using as
// reward features the set of model-free ECO-R"). Alg. 4.1 steps 1-5 at the
// BC parameters, as CR-IRL.
struct EcoRInputs {
  Matrix phi;        // (|S| |A|) x p
  Vector mu_e;       // empirical feature expectations of the expert
  FiniteMdp model;   // estimated transitions
};

absl::StatusOr<EcoRInputs> TaxiEcoRInputs(const TaxiInput& in) {
  CRIRL_ASSIGN_OR_RETURN(
      BoltzmannPolicy policy,
      BoltzmannPolicy::Create(in.expert->features, taxi::kNumActions, in.expert->eps));
  CRIRL_ASSIGN_OR_RETURN(BcResult bc, FitBoltzmann(policy, SamplesFromDataset(*in.data)));
  const VisitedPairs pairs = VisitedPairs::FromDataset(*in.data);
  const Matrix pi = policy.ProbabilityTable(bc.theta);
  const Vector delta =
      EstimateOccupancy(pairs, *in.data, OccupancyEstimator::kStateTimesPolicy, pi);
  const ScoreMatrix scores = ComputeScores(policy, bc.theta, pairs);
  CRIRL_ASSIGN_OR_RETURN(EcoQResult eco_q, ComputeEcoQ(scores.scores, delta, 0));
  const SparseMatrix op = in.eco_r == EcoRMode::kModelFree
                              ? ModelFreeShapingOperator(pairs, pi)
                              : ModelBasedBellmanOperator(pairs, *in.data, pi);
  CRIRL_ASSIGN_OR_RETURN(EcoRResult eco_r, ComputeEcoR(op, eco_q.phi));
  EcoRInputs out;
  CRIRL_ASSIGN_OR_RETURN(out.phi, ExtendPairFeatures(pairs, eco_r.psi, taxi::kNumStates,
                                                     taxi::kNumActions));
  TransitionModelOptions tm;
  tm.absorbing_state = taxi::kAbsorbingState;
  CRIRL_ASSIGN_OR_RETURN(TransitionModelResult model,
                         EstimateTransitionModel(*in.data, taxi::kNumStates, taxi::kNumActions,
                                                 tm));
  out.model = std::move(model.mdp);
  CRIRL_ASSIGN_OR_RETURN(out.mu_e,
                         EmpiricalFeatureExpectations(*in.data, taxi::kNumActions, out.phi));
  return out;
}

absl::StatusOr<FiniteProduct> TaxiMaxEnt(const TaxiInput& in) {
  CRIRL_ASSIGN_OR_RETURN(EcoRInputs e, TaxiEcoRInputs(in));
  CRIRL_ASSIGN_OR_RETURN(MaxEntIrlResult irl, SolveMaxEntIrl(e.model, e.phi, e.mu_e));
  return FiniteProduct{std::move(irl.reward), std::nullopt};
}

absl::StatusOr<FiniteProduct> TaxiLpal(const TaxiInput& in) {
  CRIRL_ASSIGN_OR_RETURN(EcoRInputs e, TaxiEcoRInputs(in));
  absl::StatusOr<LpalResult> lp = SolveLpal(e.model, e.phi, e.mu_e);
  if (!lp.ok() && lp.status().code() == absl::StatusCode::kInternal) {
    // The simplex can fail numerically on ECO-R features (GLP_EFAIL); the
    // interior-point method is the documented alternative.
    LpalOptions interior;
    interior.method = LpMethod::kInteriorPoint;
    lp = SolveLpal(e.model, e.phi, e.mu_e, interior);
  }
  if (!lp.ok()) return lp.status();
  return FiniteProduct{std::nullopt, std::move(lp->policy)};
}

// Proto-Value Functions (2.4.2) made stationary and fed to the trace
// heuristic (thesis 5.2.1, Fig. 5.7): core/baselines/pvf.h SolvePvf with its
// documented defaults (shaped ECO-Q stationarity, tr-heu ratio 0.5).
absl::StatusOr<FiniteProduct> TaxiPvf(const TaxiInput& in) {
  PvfSolveOptions o;
  o.eps = in.expert->eps;
  o.completion.absorbing_state = taxi::kAbsorbingState;
  CRIRL_ASSIGN_OR_RETURN(PvfSolveResult r, SolvePvf(*in.data, &in.expert->features, o));
  if (!r.table.has_value()) return absl::InternalError("PVF returned no table");
  return FiniteProduct{std::move(*r.table), std::nullopt};
}

// The table of methods; a baseline joins as one entry.
std::vector<FiniteProducer> TaxiProducers() {
  return {
      {"true reward", false,
       [](const TaxiInput& in) -> absl::StatusOr<FiniteProduct> {
         return FiniteProduct{in.expert->mdp.reward, std::nullopt};
       }},
      {"CR-IRL", true, TaxiCrIrl},
      {"advantage", false, TaxiAdvantage},
      {"BC", false, TaxiBc},
      {"ME-IRL", true, TaxiMaxEnt},
      {"LPAL", true, TaxiLpal},
      {"PVF", false, TaxiPvf},
  };
}

absl::StatusOr<EvaluationResult> EvaluateProduct(const FiniteProduct& p,
                                                 const TaxiEvaluationOptions& o,
                                                 const ProgressCallback& progress) {
  if (p.reward) return EvaluateTaxiReward(&*p.reward, o, progress);
  return EvaluateTaxiPolicy(*p.policy, o);
}

}  // namespace

absl::Status TaxiExperimentOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(Positive(runs, "runs"));
  CRIRL_RETURN_IF_ERROR(Positive(iterations, "iterations"));
  CRIRL_RETURN_IF_ERROR(Positive(eval_every, "eval_every"));
  CRIRL_RETURN_IF_ERROR(Positive(expert_episodes, "expert_episodes"));
  CRIRL_RETURN_IF_ERROR(Positive(sensitivity_iterations, "sensitivity_iterations"));
  CRIRL_RETURN_IF_ERROR(AllPositive(trajectory_counts, "trajectory_counts"));
  for (double e : eps) {
    if (!(e >= 0.0 && e < 1.0)) return absl::InvalidArgumentError("eps: values must be in [0, 1)");
  }
  if (eps.empty()) return absl::InvalidArgumentError("eps: empty");
  return absl::OkStatus();
}

TaxiExperimentOptions QuickTaxiExperiment() {
  TaxiExperimentOptions o;
  o.runs = 2;
  o.iterations = 100;
  o.eval_every = 10;
  o.trajectory_counts = {10, 100};
  o.sensitivity_iterations = 60;
  o.include_baselines = false;
  o.model_based = true;
  return o;
}

absl::StatusOr<ExperimentReport> RunTaxiExperiment(const TaxiExperimentOptions& options,
                                                   const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  ExperimentReport rep;
  rep.name = "taxi";
  rep.notes.push_back(absl::StrFormat(
      "REINFORCE (optimal baseline) + Adam lr 0.008, 100 episodes/iteration, theta0 = 0, "
      "%d iterations, %d runs (95%% t-intervals), %d expert trajectories, seed %llu",
      options.iterations, options.runs, options.expert_episodes,
      static_cast<unsigned long long>(options.seed)));
  rep.notes.push_back(
      "Return = exact undiscounted expected return over the 100-step horizon on the true reward; "
      "KL = exact KL(expert || learned) (4.2); speed = first iteration reaching 90% of the way "
      "from the uniform policy's return to the expert's (never reached = iterations + 1).");
  std::vector<FiniteProducer> producers = TaxiProducers();
  if (!options.include_baselines) {
    std::erase_if(producers,
                  [](const FiniteProducer& p) {
                    return p.name == "ME-IRL" || p.name == "LPAL" || p.name == "PVF";
                  });
  }
  std::vector<EcoRMode> modes = {EcoRMode::kModelFree};
  if (options.model_based) modes.push_back(EcoRMode::kModelBased);
  const double never = options.iterations + 1.0;
  const double steps = static_cast<double>(options.eps.size() * modes.size());
  double done = 0.0;

  ExperimentTable speed_table{"taxi_speed",
                              "Taxi: learning speed and final return per method",
                              {"eps", "ECO-R", "method", "speed (mean it.)", "final return",
                               "final KL"},
                              {}};
  for (double eps : options.eps) {
    taxi::ExpertOptions eo;
    eo.eps = eps;
    CRIRL_ASSIGN_OR_RETURN(taxi::Expert expert, taxi::MakeExpert(eo));
    SamplingOptions so;
    so.num_episodes = options.expert_episodes;
    so.horizon = taxi::kHorizon;
    so.seed = options.seed;
    CRIRL_ASSIGN_OR_RETURN(FiniteDataset data, SampleEpisodes(expert.mdp, expert.policy, so));
    TaxiEvaluationOptions to;
    to.runs = options.runs;
    to.iterations = options.iterations;
    to.eval_every = options.eval_every;
    to.seed = options.seed;
    to.expert_eps = eps;
    std::vector<std::pair<std::string, EvaluationResult>> cache;  // mode-independent ones
    for (EcoRMode mode : modes) {
      const bool mf = mode == EcoRMode::kModelFree;
      ExperimentFigure ret_fig{FigId(mf ? "fig5_3" : "fig5_5", "eps", eps),
                               absl::StrFormat("Fig. %s (eps = %g): Taxi average return, %s ECO-R",
                                               mf ? "5.3" : "5.5", eps,
                                               mf ? "model-free" : "model-based"),
                               "REINFORCE iteration", "average return (true reward)", {},
                               mf ? "Model-free CR-IRL outperforms the original reward in "
                                    "convergence speed regardless of the exploration level; BC is "
                                    "very susceptible to noise."
                                  : "Model-based ECO-R has no relevant impact on CR-IRL."};
      ExperimentFigure kl_fig{FigId(mf ? "fig5_4" : "fig5_6", "eps", eps),
                              absl::StrFormat("Fig. %s (eps = %g): KL(expert || learned), %s ECO-R",
                                              mf ? "5.4" : "5.6", eps,
                                              mf ? "model-free" : "model-based"),
                              "REINFORCE iteration", "KL divergence", {},
                              "Faster convergence of CR-IRL over the original reward (and ME-IRL)."};
      std::vector<double> xs;
      const TaxiInput in{&expert, &data, mode};
      for (const FiniteProducer& p : producers) {
        const EvaluationResult* r = nullptr;
        EvaluationResult fresh;
        if (!p.depends_on_eco_r) {
          for (auto& [n, c] : cache) {
            if (n == p.name) r = &c;
          }
        }
        if (r == nullptr) {
          absl::StatusOr<FiniteProduct> produced = p.produce(in);
          if (!produced.ok() && p.name != "CR-IRL" && p.name != "true reward") {
            // A baseline that fails (e.g. LPAL's LP numerically) is reported,
            // not fatal for the other methods.
            rep.notes.push_back(absl::StrFormat("eps %g, %s ECO-R: %s failed: %s", eps,
                                                mf ? "model-free" : "model-based", p.name,
                                                std::string(produced.status().message())));
            continue;
          }
          if (!produced.ok()) return produced.status();
          FiniteProduct prod = std::move(*produced);
          CRIRL_ASSIGN_OR_RETURN(
              fresh, EvaluateProduct(prod, to,
                                     SubProgress(progress, done / steps, (done + 0.25) / steps)));
          if (!p.depends_on_eco_r) {
            cache.emplace_back(p.name, fresh);
            r = &cache.back().second;
          } else {
            r = &fresh;
          }
        }
        if (xs.empty() && r->iterations.size() > 1) {
          for (int32_t it : r->iterations) xs.push_back(it);
        }
        ret_fig.series.push_back(SeriesFrom(p.name, *r, "return"));
        kl_fig.series.push_back(SeriesFrom(p.name, *r, "kl"));
        const MetricCurves* ret = r->Find("return");
        const MetricCurves* kl = r->Find("kl");
        const double final_ret = ret->summary.mean(ret->summary.mean.size() - 1);
        const double final_kl = kl->summary.mean(kl->summary.mean.size() - 1);
        const double speed = r->iterations.size() > 1 ? MeanSpeed(*r, never) : NAN;
        rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".", p.name, ".speed"), speed);
        // Area under the mean return curve per iteration (a learning-speed
        // summary that does not need the 90% level to be reached).
        rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".", p.name, ".mean_return"),
                                ret->summary.mean.mean());
        rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".", p.name, ".final_return"), final_ret);
        rep.checks.emplace_back(absl::StrCat(kl_fig.id, ".", p.name, ".final_kl"), final_kl);
        speed_table.rows.push_back({EpsTag(eps), mf ? "model-free" : "model-based", p.name,
                                    std::isnan(speed) ? "-" : Fmt(speed), Fmt(final_ret),
                                    Fmt(final_kl)});
        if (rep.seeds.empty()) rep.seeds = r->seeds;
        if (p.name == "true reward") {
          rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".expert_return"),
                                  *r->Reference("expert_return"));
          rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".uniform_return"),
                                  *r->Reference("uniform_return"));
        }
      }
      for (Series& s : ret_fig.series) s = Flat(std::move(s), xs);
      for (Series& s : kl_fig.series) s = Flat(std::move(s), xs);
      rep.figures.push_back(std::move(ret_fig));
      rep.figures.push_back(std::move(kl_fig));
      done += 1.0;
    }

    // Fig. 5.8-5.9: final return / KL against the number of trajectories.
    if (!options.trajectory_counts.empty()) {
      ExperimentFigure ret_fig{FigId("fig5_8", "eps", eps),
                               absl::StrFormat("Fig. 5.8 (eps = %g): Taxi return after %d "
                                               "iterations vs expert trajectories",
                                               eps, options.sensitivity_iterations),
                               "expert trajectories", "average return (true reward)", {},
                               "CR-IRL is sensitive to the number of trajectories only when "
                               "eps = 0.1; BC improves with the number of trajectories."};
      ExperimentFigure kl_fig{FigId("fig5_9", "eps", eps),
                              absl::StrFormat("Fig. 5.9 (eps = %g): KL vs expert trajectories", eps),
                              "expert trajectories", "KL divergence", {},
                              "See Fig. 5.8."};
      TaxiEvaluationOptions so_eval = to;
      so_eval.iterations = options.sensitivity_iterations;
      so_eval.eval_every = options.sensitivity_iterations;
      for (const FiniteProducer& p : producers) {
        if (p.name == "true reward" || p.name == "advantage") continue;  // data-independent
        Series rs{p.name, {}, {}, {}, {}}, ks{p.name, {}, {}, {}, {}};
        for (int32_t count : options.trajectory_counts) {
          SamplingOptions sampling;
          sampling.num_episodes = count;
          sampling.horizon = taxi::kHorizon;
          sampling.seed = options.seed + 1000;
          CRIRL_ASSIGN_OR_RETURN(FiniteDataset d,
                                 SampleEpisodes(expert.mdp, expert.policy, sampling));
          absl::StatusOr<FiniteProduct> prod =
              p.produce(TaxiInput{&expert, &d, EcoRMode::kModelFree});
          if (!prod.ok() && p.name != "CR-IRL") {
            rep.notes.push_back(absl::StrFormat("Fig. 5.8 eps %g, %d trajectories: %s failed: %s",
                                                eps, count, p.name,
                                                std::string(prod.status().message())));
            continue;
          }
          if (!prod.ok()) return prod.status();
          CRIRL_ASSIGN_OR_RETURN(EvaluationResult r, EvaluateProduct(*prod, so_eval, {}));
          for (auto [metric, series] :
               {std::pair<const char*, Series*>{"return", &rs}, {"kl", &ks}}) {
            const MetricCurves* m = r.Find(metric);
            const Eigen::Index last = m->summary.mean.size() - 1;
            series->x.push_back(count);
            series->mean.push_back(m->summary.mean(last));
            series->lower.push_back(m->summary.lower(last));
            series->upper.push_back(m->summary.upper(last));
          }
          rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".", p.name, ".n", count),
                                  rs.mean.back());
        }
        ret_fig.series.push_back(std::move(rs));
        kl_fig.series.push_back(std::move(ks));
      }
      rep.figures.push_back(std::move(ret_fig));
      rep.figures.push_back(std::move(kl_fig));
    }
  }
  rep.tables.push_back(std::move(speed_table));
  rep.notes.push_back(
      "Methods: true reward, CR-IRL (tr-proj, completion with the minimum visited reward, "
      "absorbing state shifted to 0), the expert's advantage function A = Q - V on the true "
      "reward, BC (ML eps-Boltzmann policy, evaluated as it is), ME-IRL (reward) and LPAL "
      "(policy, evaluated as it is) on the ECO-R features of the same mode with the transition "
      "model estimated from the trajectories (5.2), and PVF (proto-value functions made "
      "stationary and fed to tr-heu, ratio 0.5; full variant only, like ME-IRL and LPAL).");
  return rep;
}

// ---------------------------------------------------------------------------
// LQG.

namespace {

struct LqgRewardSet {
  std::vector<std::pair<std::string, BatchReward>> rewards;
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
    set.rewards.emplace_back("true reward", LqgTrueReward(spec));
    set.rewards.emplace_back("advantage", LqgAdvantageReward(spec, kstar, sigma2));
  }
  ContinuousCrIrlOptions co;
  co.covariance = Matrix::Constant(1, 1, sigma2);
  co.knn = knn;
  CRIRL_ASSIGN_OR_RETURN(ContinuousCrIrlResult cr, SolveContinuous(data, co));
  set.rewards.emplace_back("CR-IRL", KnnBatchReward(*cr.model));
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
  for (auto [name, kind] : {std::pair<const char*, LqgGirlFeatures>{"GIRL-square",
                                                                   LqgGirlFeatures::kSquare},
                            {"GIRL-abs-val", LqgGirlFeatures::kAbsoluteValue}}) {
    CRIRL_ASSIGN_OR_RETURN(Matrix f, LqgRewardFeatures(s, a, kind));
    CRIRL_ASSIGN_OR_RETURN(GirlResult g, Girl(data, pol, theta, f));
    set.rewards.emplace_back(name, LinearFeatureReward(g.weights, kind));
  }
  return set;
}

}  // namespace

absl::Status LqgExperimentOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(Positive(runs, "runs"));
  CRIRL_RETURN_IF_ERROR(Positive(iterations, "iterations"));
  CRIRL_RETURN_IF_ERROR(Positive(record_every, "record_every"));
  CRIRL_RETURN_IF_ERROR(Positive(expert_episodes, "expert_episodes"));
  CRIRL_RETURN_IF_ERROR(Positive(table_repeats, "table_repeats"));
  CRIRL_RETURN_IF_ERROR(Positive(sensitivity_runs, "sensitivity_runs"));
  CRIRL_RETURN_IF_ERROR(AllPositive(sigma2, "sigma2"));
  CRIRL_RETURN_IF_ERROR(AllPositive(trajectory_counts, "trajectory_counts"));
  CRIRL_RETURN_IF_ERROR(AllPositive(neighbours, "neighbours"));
  if (sigma2.empty()) return absl::InvalidArgumentError("sigma2: empty");
  return absl::OkStatus();
}

LqgExperimentOptions QuickLqgExperiment() {
  LqgExperimentOptions o;
  o.runs = 2;
  o.iterations = 300;  // Adam moves k by <= ~0.002 per step: 300 to reach k*
  o.record_every = 10;
  o.table_repeats = 2;
  o.trajectory_counts = {5, 20};
  o.neighbours = {1, 50};
  o.sensitivity_runs = 1;
  return o;
}

absl::StatusOr<ExperimentReport> RunLqgExperiment(const LqgExperimentOptions& options,
                                                  const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const lqg::LqgSpec spec = lqg::Spec1D();
  CRIRL_ASSIGN_OR_RETURN(Matrix K, lqg::OptimalGain(spec));
  const double kstar = K(0, 0);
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

  // Tables 5.2 / 5.3.
  const std::vector<std::string> names = {"true reward", "advantage", "CR-IRL", "GIRL-abs-val",
                                          "GIRL-square"};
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
      names.size(), std::vector<std::vector<double>>(options.sigma2.size()));
  auto hvals = gvals;
  for (size_t si = 0; si < options.sigma2.size(); ++si) {
    const double s2 = options.sigma2[si];
    for (int32_t rep_i = 0; rep_i < options.table_repeats; ++rep_i) {
      lqg::SamplingOptions so;
      so.num_episodes = options.expert_episodes;
      so.seed = options.seed + 100 + static_cast<uint64_t>(rep_i);
      CRIRL_ASSIGN_OR_RETURN(ContinuousDataset d,
                             lqg::SampleEpisodes(spec, K, Matrix::Constant(1, 1, s2), so));
      CRIRL_ASSIGN_OR_RETURN(LqgRewardSet set, LqgRewards(spec, d, kstar, s2, true, knn));
      // At the expert's ML parameter, the point where CR-IRL and GIRL
      // impose their conditions.
      CRIRL_ASSIGN_OR_RETURN(GaussianLinearPolicy pol,
                             GaussianLinearPolicy::Create(Matrix::Constant(1, 1, s2), 1));
      CRIRL_ASSIGN_OR_RETURN(Vector theta_ml, FitGaussianLinearPolicy(pol, d));
      for (auto& [name, reward] : set.rewards) {
        const size_t idx = static_cast<size_t>(
            std::find(names.begin(), names.end(), name) - names.begin());
        if (idx >= names.size()) continue;
        CRIRL_ASSIGN_OR_RETURN(GradientHessianEstimate gh,
                               LqgGradientHessian(d, reward, theta_ml(0), s2, true));
        gvals[idx][si].push_back(gh.gradient_gpomdp);
        hvals[idx][si].push_back(gh.hessian);
      }
    }
  }
  for (size_t i = 0; i < names.size(); ++i) {
    std::vector<std::string> grow = {names[i]}, hrow = {names[i]};
    for (size_t si = 0; si < options.sigma2.size(); ++si) {
      double m, sd;
      MeanStd(gvals[i][si], &m, &sd);
      grow.push_back(PlusMinus(m, sd));
      rep.checks.emplace_back(absl::StrFormat("table5_2.%s.sigma%g", names[i], options.sigma2[si]),
                              m);
      MeanStd(hvals[i][si], &m, &sd);
      hrow.push_back(PlusMinus(m, sd));
      rep.checks.emplace_back(absl::StrFormat("table5_3.%s.sigma%g", names[i], options.sigma2[si]),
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
    lqg::SamplingOptions so;
    so.num_episodes = options.expert_episodes;
    so.seed = options.seed;
    CRIRL_ASSIGN_OR_RETURN(ContinuousDataset d,
                           lqg::SampleEpisodes(spec, K, Matrix::Constant(1, 1, s2), so));
    CRIRL_ASSIGN_OR_RETURN(LqgRewardSet set, LqgRewards(spec, d, kstar, s2, true, knn));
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
    kfig.series.push_back(Series{"k*", {0.0, static_cast<double>(options.iterations)},
                                 {kstar, kstar}, {kstar, kstar}, {kstar, kstar}, true});
    for (auto& [name, reward] : set.rewards) {
      CRIRL_ASSIGN_OR_RETURN(
          EvaluationResult r,
          EvaluateLqgReward(spec, reward, e,
                            SubProgress(progress, step / total, (step + 0.2) / total)));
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
      if (name == "true reward") {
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
      lqg::SamplingOptions sc;
      sc.num_episodes = count;
      sc.seed = options.seed + 1000;
      CRIRL_ASSIGN_OR_RETURN(ContinuousDataset dc,
                             lqg::SampleEpisodes(spec, K, Matrix::Constant(1, 1, s2), sc));
      CRIRL_ASSIGN_OR_RETURN(LqgRewardSet sc_set, LqgRewards(spec, dc, kstar, s2, false, knn));
      for (size_t m = 0; m < sc_set.rewards.size(); ++m) {
        if (ks_series.size() <= m) {
          ks_series.push_back(Series{sc_set.rewards[m].first, {}, {}, {}, {}});
          js_series.push_back(Series{sc_set.rewards[m].first, {}, {}, {}, {}});
        }
        CRIRL_ASSIGN_OR_RETURN(EvaluationResult r,
                               EvaluateLqgReward(spec, sc_set.rewards[m].second, es));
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
            absl::StrFormat("%s.%s.n%d", kn.id, sc_set.rewards[m].first, count),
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
                               EvaluateLqgReward(spec, KnnBatchReward(model), en));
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

// ---------------------------------------------------------------------------
// Car on the Hill.

namespace {

// The BC policy's deterministic rollout from s0: a = clip(K s) of the ML
// Gaussian linear policy (its mean action), scored by the true return.
struct Rollout {
  ContinuousEpisode episode;
  double discounted_return = 0.0;
  bool reached_goal = false;
};

Rollout RolloutLinear(const car_on_hill::CarOnHillSpec& spec, ConstMatrixRef K) {
  Rollout out;
  car_on_hill::State s = spec.initial_state;
  std::vector<double> ps, vs, as, rs;
  double disc = 1.0;
  for (int32_t t = 0; t < spec.horizon; ++t) {
    double a = K(0, 0) * s.position + K(0, 1) * s.velocity;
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

double DiscountedReturn(const ContinuousEpisode& e, double gamma) {
  double r = 0.0, d = 1.0;
  for (Eigen::Index t = 0; t < e.rewards.size(); ++t, d *= gamma) r += d * e.rewards(t);
  return r;
}

}  // namespace

absl::Status CarExperimentOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(Positive(runs, "runs"));
  CRIRL_RETURN_IF_ERROR(Positive(expert_episodes, "expert_episodes"));
  CRIRL_RETURN_IF_ERROR(Positive(fqi_iterations, "fqi_iterations"));
  CRIRL_RETURN_IF_ERROR(Positive(random_episodes, "random_episodes"));
  CRIRL_RETURN_IF_ERROR(Positive(num_trees, "num_trees"));
  if (expert_grid < 2) return absl::InvalidArgumentError("expert_grid: must be >= 2");
  for (double e : eps) {
    if (!(e >= 0.0 && e <= 1.0)) return absl::InvalidArgumentError("eps: values must be in [0, 1]");
  }
  if (eps.empty()) return absl::InvalidArgumentError("eps: empty");
  return absl::OkStatus();
}

CarExperimentOptions QuickCarExperiment() {
  CarExperimentOptions o;
  o.runs = 2;
  o.fqi_iterations = 15;
  o.random_episodes = 400;
  o.num_trees = 20;
  o.expert_grid = 101;
  return o;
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
  rep.notes.push_back(absl::StrFormat(
      "FQI with extra-trees (%d trees, min split 5, min leaf 2), %d iterations, %d random "
      "episodes from s0, %d runs; expert = grid DP (%d^2), %d expert trajectories; CR-IRL with "
      "the linear Gaussian policy a ~ N(K s, 1) (the thesis uses RBF features, 5.8) and the "
      "unpenalised kNN extension (k = 2, sigma = 4) over (s, a); BC = mean action of the ML "
      "linear Gaussian policy, clipped to [-4, 4].",
      options.num_trees, options.fqi_iterations, options.random_episodes, options.runs,
      options.expert_grid, options.expert_episodes));
  CarEvaluationOptions eo;
  eo.runs = options.runs;
  eo.seed = options.seed;
  eo.fqi.num_random_episodes = options.random_episodes;
  eo.fqi.fqi.iterations = options.fqi_iterations;
  eo.fqi.fqi.trees.num_trees = options.num_trees;
  std::vector<double> xs;
  for (int32_t i = 1; i <= options.fqi_iterations; ++i) xs.push_back(i);

  // The true reward's curve does not depend on eps: compute it once.
  CRIRL_ASSIGN_OR_RETURN(CarEvaluationResult truth,
                         EvaluateCarReward(spec, car_on_hill::TrueRewardFunction(), eo,
                                           SubProgress(progress, 0.0, 0.25)));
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
    ContinuousCrIrlOptions co;
    co.covariance = Matrix::Identity(1, 1);
    CRIRL_ASSIGN_OR_RETURN(ContinuousCrIrlResult cr, SolveContinuous(data, co));
    CRIRL_ASSIGN_OR_RETURN(
        CarEvaluationResult crirl,
        EvaluateCarReward(spec, KnnTransitionReward(*cr.model), eo,
                          SubProgress(progress, 0.25 + 0.75 * step / nsteps,
                                      0.25 + 0.75 * (step + 1) / nsteps)));
    CRIRL_ASSIGN_OR_RETURN(GaussianLinearPolicy pol,
                           GaussianLinearPolicy::Create(Matrix::Identity(1, 1), 2));
    CRIRL_ASSIGN_OR_RETURN(Vector theta, FitGaussianLinearPolicy(pol, data));
    Matrix K(1, 2);
    K << theta(0), theta(1);  // vec(K), action_dim 1
    const Rollout bc = RolloutLinear(spec, K);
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
    fig.series.push_back(SeriesFrom("true reward", truth.curves, "initial_return"));
    fig.series.push_back(SeriesFrom("CR-IRL", crirl.curves, "initial_return"));
    Series bcs{"BC", xs, std::vector<double>(xs.size(), bc.discounted_return),
               std::vector<double>(xs.size(), bc.discounted_return),
               std::vector<double>(xs.size(), bc.discounted_return), true};
    fig.series.push_back(bcs);
    Series ex{"expert (DP)", xs, std::vector<double>(xs.size(), expert_return),
              std::vector<double>(xs.size(), expert_return),
              std::vector<double>(xs.size(), expert_return), true};
    fig.series.push_back(ex);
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
    traj.series.push_back(TrajectorySeries("CR-IRL + FQI", crirl.trajectories[0], false));
    rep.figures.push_back(std::move(traj));

    const double cr_final = crirl.curves.Find("initial_return")->summary.mean(
        crirl.curves.Find("initial_return")->summary.mean.size() - 1);
    const double tr_final = truth.curves.Find("initial_return")->summary.mean(
        truth.curves.Find("initial_return")->summary.mean.size() - 1);
    const ContinuousEpisode& ce = crirl.trajectories[0];
    const bool cr_goal = ce.rewards.size() > 0 && ce.rewards(ce.rewards.size() - 1) > 0.0;
    const ContinuousEpisode& te = truth.trajectories[0];
    const bool tr_goal = te.rewards.size() > 0 && te.rewards(te.rewards.size() - 1) > 0.0;
    table.rows.push_back({EpsTag(eps), "true reward", Fmt(tr_final), tr_goal ? "yes" : "no",
                          std::to_string(te.num_steps())});
    table.rows.push_back({EpsTag(eps), "CR-IRL", Fmt(cr_final), cr_goal ? "yes" : "no",
                          std::to_string(ce.num_steps())});
    table.rows.push_back({EpsTag(eps), "BC", Fmt(bc.discounted_return),
                          bc.reached_goal ? "yes" : "no", std::to_string(bc.episode.num_steps())});
    table.rows.push_back({EpsTag(eps), "expert (DP)", Fmt(expert_return), "yes",
                          std::to_string(opt.episodes[0].num_steps())});
    const std::string id = fig.id;
    rep.checks.emplace_back(id + ".CR-IRL.final_return", cr_final);
    rep.checks.emplace_back(id + ".true reward.final_return", tr_final);
    rep.checks.emplace_back(id + ".CR-IRL.reached_goal", cr_goal ? 1.0 : 0.0);
    rep.checks.emplace_back(id + ".CR-IRL.steps", static_cast<double>(ce.num_steps()));
    rep.checks.emplace_back(id + ".BC.final_return", bc.discounted_return);
    rep.checks.emplace_back(id + ".expert_return", expert_return);
    // Learning speed: first FQI iteration whose return from s0 is within 1e-9
    // of the expert's (never = iterations + 1), per method (run-mean curve).
    for (auto [name, r] : {std::pair<const char*, const CarEvaluationResult*>{"CR-IRL", &crirl},
                           {"true reward", &truth}}) {
      const Vector& m = r->curves.Find("initial_return")->summary.mean;
      double first = options.fqi_iterations + 1.0;
      for (Eigen::Index i = 0; i < m.size(); ++i) {
        if (m(i) >= expert_return - 1e-9) {
          first = static_cast<double>(i + 1);
          break;
        }
      }
      rep.checks.emplace_back(absl::StrCat(id, ".", name, ".first_optimal"), first);
    }
    if (rep.seeds.empty()) rep.seeds = crirl.curves.seeds;
    step += 1.0;
  }
  rep.tables.push_back(std::move(table));
  return rep;
}

}  // namespace crirl::eval
