// Just over 500 lines: the Taxi experiment's methods, data sets, learner
// seeds and sweeps are one pipeline (Fig. 5.3-5.9) whose stages pass the
// same run cache and report; see experiments.h.
// Thesis 5.2.1: the Taxi experiment (Fig. 5.3-5.9), see experiments.h.
#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"
#include "core/baselines/lpal.h"
#include "core/baselines/maxent_irl.h"
#include "core/baselines/pair_features.h"
#include "core/baselines/pvf.h"
#include "core/baselines/transition_model.h"
#include "core/crirl.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/eval/evaluate.h"
#include "core/experiments/experiment_common.h"
#include "core/experiments/experiments.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/behavioral_cloning.h"
#include "core/steps/eco_q.h"
#include "core/steps/eco_r.h"
#include "core/steps/policy_hessian.h"

namespace crirl::eval {
namespace {

using internal::EpsTag;
using internal::FigId;
using internal::Fmt;
using internal::SeriesFrom;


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
  Method method;
  bool depends_on_eco_r;  // re-run for the model-based figures
  bool depends_on_data;   // learned from the expert data (else one result for all data sets)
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

absl::StatusOr<FiniteProduct> TaxiTrueReward(const TaxiInput& in) {
  return FiniteProduct{in.expert->mdp.reward, std::nullopt};
}

// The producer of each Taxi method; a baseline joins as one case.
FiniteProducer TaxiProducer(Method m) {
  switch (m) {
    case Method::kTrueReward: return {m, false, false, TaxiTrueReward};
    case Method::kCrIrl: return {m, true, true, TaxiCrIrl};
    case Method::kAdvantage: return {m, false, false, TaxiAdvantage};
    case Method::kBc: return {m, false, true, TaxiBc};
    case Method::kMaxEntIrl: return {m, true, true, TaxiMaxEnt};
    case Method::kLpal: return {m, true, true, TaxiLpal};
    case Method::kPvf: return {m, false, true, TaxiPvf};
    case Method::kGirlAbsVal:
    case Method::kGirlSquare: break;
  }
  return {m, false, false, nullptr};  // excluded by CheckMethods
}

// A method whose failure ends the experiment (the others are reported in a
// note and left out, e.g. LPAL's LP failing numerically).
bool Essential(Method m) { return m == Method::kTrueReward || m == Method::kCrIrl; }

absl::StatusOr<EvaluationResult> EvaluateProduct(const FiniteProduct& p,
                                                 const TaxiEvaluationOptions& o,
                                                 const ProgressCallback& progress) {
  if (p.reward) return EvaluateTaxiReward(&*p.reward, o, progress);
  return EvaluateTaxiPolicy(*p.policy, o);
}


// One method's evaluation over the data sets: per data set (or once, for a
// data-independent method) produce, then train with the learner seeds of
// that data set; the runs are merged. nullopt (with a note) when a
// non-essential method fails on some data set.
// The cache key of one unit of EvaluateOverDatasets: every setting its
// result depends on (data set d is sampled with seed `data_seed`).
std::string UnitKey(const FiniteProducer& p, const taxi::Expert& expert, EcoRMode mode,
                    const TaxiEvaluationOptions& o, int32_t expert_episodes, uint64_t data_seed) {
  return absl::StrFormat(
      "taxi.v1|method=%s|eps=%.17g|mode=%s|data=%s|expert_episodes=%d|learner=%s|runs=%d|"
      "seed=%llu|iterations=%d|episodes=%d|lr=%.17g|adam_bias_correction=%d|eval_every=%d|"
      "speed_fraction=%.17g",
      MethodName(p.method), expert.eps,
      p.depends_on_eco_r ? (mode == EcoRMode::kModelFree ? "model-free" : "model-based") : "-",
      p.depends_on_data ? std::to_string(data_seed) : "-", expert_episodes,
      FiniteLearnerName(o.learner), o.runs, static_cast<unsigned long long>(o.seed),
      o.iterations, o.episodes_per_iteration, o.learning_rate, o.adam_bias_correction ? 1 : 0,
      o.eval_every, o.speed_fraction);
}

absl::StatusOr<std::optional<EvaluationResult>> EvaluateOverDatasets(
    const FiniteProducer& p, const taxi::Expert& expert, const std::vector<FiniteDataset>& data,
    EcoRMode mode, const TaxiEvaluationOptions& to, const TaxiExperimentOptions& options,
    const ProgressCallback& progress, std::vector<std::string>* notes) {
  const int32_t num_sets = p.depends_on_data ? static_cast<int32_t>(data.size()) : 1;
  std::vector<EvaluationResult> parts;
  for (int32_t d = 0; d < num_sets; ++d) {
    TaxiEvaluationOptions o = to;
    if (p.depends_on_data) {
      o.seed = to.seed + static_cast<uint64_t>(d) * static_cast<uint64_t>(to.runs);
    } else {
      o.runs = to.runs * static_cast<int32_t>(data.size());
    }
    const std::string key = UnitKey(p, expert, mode, o, options.expert_episodes,
                                    options.seed + static_cast<uint64_t>(d));
    if (options.cache != nullptr) {
      if (std::optional<EvaluationResult> hit = options.cache->Load(key); hit.has_value()) {
        parts.push_back(std::move(*hit));
        continue;
      }
    }
    absl::StatusOr<FiniteProduct> produced = p.produce(TaxiInput{&expert, &data[d], mode});
    if (!produced.ok() && !Essential(p.method)) {
      notes->push_back(absl::StrFormat("eps %g, %s ECO-R, data set %d: %s failed: %s", expert.eps,
                                       mode == EcoRMode::kModelFree ? "model-free" : "model-based",
                                       d, MethodName(p.method),
                                       std::string(produced.status().message())));
      return std::optional<EvaluationResult>();
    }
    if (!produced.ok()) return produced.status();
    CRIRL_ASSIGN_OR_RETURN(
        EvaluationResult r,
        EvaluateProduct(*produced, o,
                        SubProgress(progress, static_cast<double>(d) / num_sets,
                                    static_cast<double>(d + 1) / num_sets)));
    if (options.cache != nullptr) CRIRL_RETURN_IF_ERROR(options.cache->Store(key, r));
    parts.push_back(std::move(r));
  }
  CRIRL_ASSIGN_OR_RETURN(EvaluationResult merged, internal::MergeRuns(std::move(parts)));
  return std::optional<EvaluationResult>(std::move(merged));
}

}  // namespace

absl::Status TaxiExperimentOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(internal::Positive({{"runs", runs}, {"iterations", iterations},
      {"eval_every", eval_every}, {"expert_episodes", expert_episodes},
      {"sensitivity_iterations", sensitivity_iterations}, {"datasets", datasets}}));
  CRIRL_RETURN_IF_ERROR(internal::AllPositive(trajectory_counts, "trajectory_counts"));
  CRIRL_RETURN_IF_ERROR(internal::AllPositive(checkpoints, "checkpoints"));
  CRIRL_RETURN_IF_ERROR(internal::CheckMethods(methods, TaxiMethods(), "methods"));
  if (std::find(methods.begin(), methods.end(), Method::kTrueReward) == methods.end()) {
    return absl::InvalidArgumentError(
        "methods: must include the true reward (the reference of every figure)");
  }
  for (double e : eps) {
    if (!(e >= 0.0 && e < 1.0)) return absl::InvalidArgumentError("eps: values must be in [0, 1)");
  }
  if (eps.empty()) return absl::InvalidArgumentError("eps: empty");
  return absl::OkStatus();
}

TaxiExperimentOptions QuickTaxiExperiment() {
  return {.runs = 2,
          .iterations = 100,
          .eval_every = 10,
          .model_based = true,
          .methods = {Method::kTrueReward, Method::kCrIrl, Method::kAdvantage, Method::kBc},
          .trajectory_counts = {10, 100},
          .sensitivity_iterations = 60};
}

absl::StatusOr<ExperimentReport> RunTaxiExperiment(const TaxiExperimentOptions& options,
                                                   const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  ExperimentReport rep;
  rep.name = "taxi";
  rep.notes.push_back(absl::StrFormat(
      "REINFORCE (optimal baseline) + Adam lr 0.008 (%s), 100 episodes/iteration, theta0 = 0, "
      "Boltzmann policy on the thesis's 40 state features (240 parameters), %d iterations, %d "
      "expert data set(s) x %d learner run(s) (95%% t-intervals over all), %d expert "
      "trajectories, seed %llu",
      options.adam_bias_correction ? "bias-corrected" : "without bias correction, as the authors",
      options.iterations, options.datasets, options.runs, options.expert_episodes,
      static_cast<unsigned long long>(options.seed)));
  rep.notes.push_back(
      "Return = exact undiscounted expected return over the 100-step horizon on the true reward; "
      "KL = exact KL(expert || learned) (4.2); speed = first iteration reaching 90% of the way "
      "from the uniform policy's return to the expert's (never reached = iterations + 1).");
  std::vector<FiniteProducer> producers;
  for (Method m : options.methods) producers.push_back(TaxiProducer(m));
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
  std::vector<int32_t> checkpoints;
  for (int32_t c : options.checkpoints) {
    if (c <= options.iterations && c % options.eval_every == 0) checkpoints.push_back(c);
  }
  ExperimentTable checkpoint_table{"taxi_checkpoints",
                                   "Taxi: mean return (true reward) after n REINFORCE iterations",
                                   {"eps", "ECO-R", "method"},
                                   {}};
  for (int32_t c : checkpoints) checkpoint_table.header.push_back(absl::StrCat("n = ", c));
  checkpoint_table.header.push_back("runs");
  for (double eps : options.eps) {
    taxi::ExpertOptions eo;
    eo.eps = eps;
    CRIRL_ASSIGN_OR_RETURN(taxi::Expert expert, taxi::MakeExpert(eo));
    rep.notes.push_back(absl::StrFormat(
        "eps %g expert: exact return %.4g (optimum %.4g), min over states of pi(a*|s) %.4f", eps,
        expert.expert_return, expert.optimal_return, expert.min_greedy_probability));
    std::vector<FiniteDataset> datasets;
    for (int32_t d = 0; d < options.datasets; ++d) {
      SamplingOptions so;
      so.num_episodes = options.expert_episodes;
      so.horizon = taxi::kHorizon;
      so.seed = options.seed + static_cast<uint64_t>(d);
      CRIRL_ASSIGN_OR_RETURN(FiniteDataset data, SampleEpisodes(expert.mdp, expert.policy, so));
      datasets.push_back(std::move(data));
    }
    const TaxiEvaluationOptions to{.runs = options.runs,
                                   .iterations = options.iterations,
                                   .adam_bias_correction = options.adam_bias_correction,
                                   .eval_every = options.eval_every,
                                   .seed = options.seed,
                                   .expert_eps = eps};
    std::vector<std::pair<Method, EvaluationResult>> cache;  // mode-independent ones
    for (EcoRMode mode : modes) {
      const bool mf = mode == EcoRMode::kModelFree;
      const char* mode_name = mf ? "model-free" : "model-based";
      ExperimentFigure ret_fig{FigId(mf ? "fig5_3" : "fig5_5", "eps", eps),
                               absl::StrFormat("Fig. %s (eps = %g): Taxi average return, %s ECO-R",
                                               mf ? "5.3" : "5.5", eps, mode_name),
                               "REINFORCE iteration", "average return (true reward)", {},
                               mf ? "Model-free CR-IRL outperforms the original reward in "
                                    "convergence speed regardless of the exploration level; BC is "
                                    "very susceptible to noise."
                                  : "Model-based ECO-R has no relevant impact on CR-IRL."};
      ExperimentFigure kl_fig{FigId(mf ? "fig5_4" : "fig5_6", "eps", eps),
                              absl::StrFormat("Fig. %s (eps = %g): KL(expert || learned), %s ECO-R",
                                              mf ? "5.4" : "5.6", eps, mode_name),
                              "REINFORCE iteration", "KL divergence", {},
                              "Faster convergence of CR-IRL over the original reward (and ME-IRL)."};
      std::vector<double> xs;
      for (size_t pi = 0; pi < producers.size(); ++pi) {
        const FiniteProducer& p = producers[pi];
        const std::string name(MethodName(p.method));
        const EvaluationResult* r = nullptr;
        std::optional<EvaluationResult> fresh;
        if (!p.depends_on_eco_r) {
          for (auto& [m, c] : cache) {
            if (m == p.method) r = &c;
          }
        }
        if (r == nullptr) {
          const double lo = (done + static_cast<double>(pi) / producers.size()) / steps;
          const double hi = (done + static_cast<double>(pi + 1) / producers.size()) / steps;
          CRIRL_ASSIGN_OR_RETURN(fresh, EvaluateOverDatasets(p, expert, datasets, mode, to, options,
                                                             SubProgress(progress, lo, hi),
                                                             &rep.notes));
          if (!fresh.has_value()) continue;
          if (!p.depends_on_eco_r) {
            cache.emplace_back(p.method, std::move(*fresh));
            r = &cache.back().second;
          } else {
            r = &*fresh;
          }
        }
        if (xs.empty() && r->iterations.size() > 1) {
          for (int32_t it : r->iterations) xs.push_back(it);
        }
        ret_fig.series.push_back(SeriesFrom(name, *r, "return"));
        kl_fig.series.push_back(SeriesFrom(name, *r, "kl"));
        const MetricCurves* ret = r->Find("return");
        const MetricCurves* kl = r->Find("kl");
        const double final_ret = ret->summary.mean(ret->summary.mean.size() - 1);
        const double final_kl = kl->summary.mean(kl->summary.mean.size() - 1);
        const double speed = r->iterations.size() > 1 ? internal::MeanSpeed(*r, never) : NAN;
        rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".", name, ".speed"), speed);
        // Area under the mean return curve per iteration (a learning-speed
        // summary that does not need the 90% level to be reached).
        rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".", name, ".mean_return"),
                                ret->summary.mean.mean());
        rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".", name, ".final_return"), final_ret);
        rep.checks.emplace_back(absl::StrCat(kl_fig.id, ".", name, ".final_kl"), final_kl);
        speed_table.rows.push_back({EpsTag(eps), mode_name, name,
                                    std::isnan(speed) ? "-" : Fmt(speed), Fmt(final_ret),
                                    Fmt(final_kl)});
        std::vector<std::string> row = {EpsTag(eps), mode_name, name};
        for (int32_t c : checkpoints) {
          const double v = internal::MeanAt(*r, "return", c);
          rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".", name, ".return_at", c), v);
          row.push_back(Fmt(v));
        }
        row.push_back(std::to_string(ret->runs.size()));
        checkpoint_table.rows.push_back(std::move(row));
        if (rep.seeds.empty()) rep.seeds = r->seeds;
        if (p.method == Method::kTrueReward) {
          rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".expert_return"),
                                  *r->Reference("expert_return"));
          rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".uniform_return"),
                                  *r->Reference("uniform_return"));
        }
      }
      for (Series& s : ret_fig.series) s = internal::Flat(std::move(s), xs);
      for (Series& s : kl_fig.series) s = internal::Flat(std::move(s), xs);
      rep.figures.push_back(std::move(ret_fig));
      rep.figures.push_back(std::move(kl_fig));
      done += 1.0;
    }

    // Fig. 5.8-5.9: final return / KL against the number of trajectories
    // (one data set per count).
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
        if (!p.depends_on_data) continue;
        const std::string name(MethodName(p.method));
        Series rs{name, {}, {}, {}, {}}, ks{name, {}, {}, {}, {}};
        for (int32_t count : options.trajectory_counts) {
          SamplingOptions sampling;
          sampling.num_episodes = count;
          sampling.horizon = taxi::kHorizon;
          sampling.seed = options.seed + 1000;
          CRIRL_ASSIGN_OR_RETURN(FiniteDataset d,
                                 SampleEpisodes(expert.mdp, expert.policy, sampling));
          absl::StatusOr<FiniteProduct> prod =
              p.produce(TaxiInput{&expert, &d, EcoRMode::kModelFree});
          if (!prod.ok()) {
            // Few trajectories can leave no ECO-R direction (the policy rank
            // fills |D|): a point of the sweep, not the experiment, fails.
            rep.notes.push_back(absl::StrFormat("Fig. 5.8 eps %g, %d trajectories: %s failed: %s",
                                                eps, count, name,
                                                std::string(prod.status().message())));
            continue;
          }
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
          rep.checks.emplace_back(absl::StrCat(ret_fig.id, ".", name, ".n", count),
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
  if (!checkpoints.empty()) rep.tables.push_back(std::move(checkpoint_table));
  rep.notes.push_back(
      "Methods: true reward, CR-IRL (tr-proj, completion with the minimum visited reward, "
      "absorbing state shifted to 0), the expert's advantage function A = Q - V on the true "
      "reward, BC (ML eps-Boltzmann policy, evaluated as it is), ME-IRL (reward) and LPAL "
      "(policy, evaluated as it is) on the ECO-R features of the same mode with the transition "
      "model estimated from the trajectories (5.2), and PVF (proto-value functions made "
      "stationary and fed to tr-heu, ratio 0.5; full variant only, like ME-IRL and LPAL).");
  return rep;
}

}  // namespace crirl::eval
