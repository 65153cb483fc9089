#include "core/eval/evaluate.h"

#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/enum_names.h"
#include "core/base/status_macros.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/eval/finite_policy_gradient.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"

namespace crirl::eval {
namespace {

// Curve points 0, every, 2 every, ... and `last` (always included).
std::vector<int32_t> RecordedIterations(int32_t last, int32_t every) {
  std::vector<int32_t> its;
  for (int32_t i = 0; i < last; i += every) its.push_back(i);
  its.push_back(last);
  return its;
}

absl::Status Summarise(EvaluationResult& result) {
  for (MetricCurves& m : result.metrics) {
    if (m.runs.empty()) return absl::InternalError("metric " + m.name + " has no runs");
    for (const Vector& run : m.runs) {
      for (Eigen::Index i = 0; i < run.size(); ++i) {
        if (!std::isfinite(run(i))) {
          return absl::FailedPreconditionError(
              absl::StrCat("metric ", m.name, " is not finite at iteration ",
                           result.iterations[static_cast<size_t>(i)]));
        }
      }
    }
    if (m.runs.size() == 1) {
      // One run (or a deterministic learner): no interval; report the point.
      m.summary.num_runs = 1;
      m.summary.mean = m.runs[0];
      m.summary.half_width = Vector::Zero(m.runs[0].size());
      m.summary.lower = m.runs[0];
      m.summary.upper = m.runs[0];
    } else {
      CRIRL_ASSIGN_OR_RETURN(m.summary, AggregateCurves(m.runs));
    }
  }
  return absl::OkStatus();
}

Matrix UniformPolicy(int32_t num_states, int32_t num_actions) {
  return Matrix::Constant(num_states, num_actions, 1.0 / num_actions);
}

Matrix GreedyTable(ConstMatrixRef q) {
  Matrix pi = Matrix::Zero(q.rows(), q.cols());
  for (Eigen::Index s = 0; s < q.rows(); ++s) {
    Eigen::Index best = 0;
    q.row(s).maxCoeff(&best);  // lowest index on ties
    pi(s, best) = 1.0;
  }
  return pi;
}

struct TaxiContext {
  taxi::Expert expert;
  double uniform_return = 0.0;
  double optimal_return = 0.0;
};

absl::StatusOr<TaxiContext> MakeTaxiContext(const TaxiEvaluationOptions& options) {
  TaxiContext c;
  taxi::ExpertOptions eo;
  eo.eps = options.expert_eps;
  CRIRL_ASSIGN_OR_RETURN(c.expert, taxi::MakeExpert(eo));
  const FiniteMdp& mdp = c.expert.mdp;
  CRIRL_ASSIGN_OR_RETURN(
      FiniteHorizonReturn u,
      ExactFiniteHorizonReturn(mdp, mdp.reward, UniformPolicy(mdp.num_states, mdp.num_actions),
                               taxi::kHorizon));
  c.uniform_return = u.undiscounted;
  Matrix optimal = Matrix::Zero(mdp.num_states, mdp.num_actions);
  for (int32_t s = 0; s < mdp.num_states; ++s) optimal(s, c.expert.optimal_actions[s]) = 1.0;
  CRIRL_ASSIGN_OR_RETURN(FiniteHorizonReturn o,
                         ExactFiniteHorizonReturn(mdp, mdp.reward, optimal, taxi::kHorizon));
  c.optimal_return = o.undiscounted;
  return c;
}

struct TaxiPoint {
  double undiscounted, discounted, kl;
};

absl::StatusOr<TaxiPoint> TaxiMetrics(const TaxiContext& c, ConstMatrixRef policy) {
  const FiniteMdp& mdp = c.expert.mdp;
  CRIRL_ASSIGN_OR_RETURN(FiniteHorizonReturn r,
                         ExactFiniteHorizonReturn(mdp, mdp.reward, policy, taxi::kHorizon));
  CRIRL_ASSIGN_OR_RETURN(double kl,
                         ExpertKlDivergence(mdp, c.expert.policy, policy, taxi::kHorizon));
  return TaxiPoint{r.undiscounted, r.discounted, kl};
}

void AddTaxiReferences(const TaxiContext& c, EvaluationResult& result) {
  const FiniteMdp& mdp = c.expert.mdp;
  auto expert = ExactFiniteHorizonReturn(mdp, mdp.reward, c.expert.policy, taxi::kHorizon);
  result.reference = {{"expert_return", expert.ok() ? expert->undiscounted : NAN},
                      {"optimal_return", c.optimal_return},
                      {"uniform_return", c.uniform_return}};
}

}  // namespace

const MetricCurves* EvaluationResult::Find(std::string_view name) const {
  for (const MetricCurves& m : metrics) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

std::optional<double> EvaluationResult::Reference(std::string_view name) const {
  for (const auto& [n, v] : reference) {
    if (n == name) return v;
  }
  return std::nullopt;
}

constexpr EnumName<FiniteLearner> kFiniteLearners[] = {
    {FiniteLearner::kReinforce, "reinforce"},
    {FiniteLearner::kGpomdp, "gpomdp"},
    {FiniteLearner::kValueIteration, "value-iteration"}};

std::string_view FiniteLearnerName(FiniteLearner learner) {
  return NameIn(kFiniteLearners, learner, "?");
}

absl::StatusOr<FiniteLearner> ParseFiniteLearner(std::string_view name) {
  return ParseIn(kFiniteLearners, name, "learner: unknown ", '"');
}

absl::Status TaxiEvaluationOptions::Validate() const {
  if (runs < 1) return absl::InvalidArgumentError(absl::StrCat("runs: must be >= 1, got ", runs));
  if (iterations < 1) {
    return absl::InvalidArgumentError(absl::StrCat("iterations: must be >= 1, got ", iterations));
  }
  if (episodes_per_iteration < 2) {
    return absl::InvalidArgumentError(absl::StrCat(
        "episodes_per_iteration: must be >= 2, got ", episodes_per_iteration));
  }
  if (!(learning_rate > 0.0) || !std::isfinite(learning_rate)) {
    return absl::InvalidArgumentError(
        absl::StrCat("learning_rate: must be > 0 and finite, got ", learning_rate));
  }
  if (eval_every < 1) {
    return absl::InvalidArgumentError(absl::StrCat("eval_every: must be >= 1, got ", eval_every));
  }
  if (!(expert_eps >= 0.0 && expert_eps < 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("expert_eps: must be in [0, 1), got ", expert_eps));
  }
  if (learner_features.size() > 0 &&
      (learner_features.rows() != taxi::kNumStates || !learner_features.allFinite())) {
    return absl::InvalidArgumentError(absl::StrCat(
        "learner_features: ", learner_features.rows(), " rows, expected ", taxi::kNumStates,
        " finite rows (one per Taxi state, the absorbing state included)"));
  }
  if (!(speed_fraction > 0.0 && speed_fraction <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("speed_fraction: must be in (0, 1], got ", speed_fraction));
  }
  return absl::OkStatus();
}

absl::StatusOr<EvaluationResult> EvaluateTaxiReward(const Matrix* reward,
                                                    const TaxiEvaluationOptions& options,
                                                    const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  CRIRL_ASSIGN_OR_RETURN(TaxiContext c, MakeTaxiContext(options));
  const FiniteMdp& mdp = c.expert.mdp;
  const Matrix& training = reward != nullptr ? *reward : mdp.reward;
  if (training.rows() != mdp.num_states || training.cols() != mdp.num_actions) {
    return absl::InvalidArgumentError(
        absl::StrCat("reward: is ", training.rows(), " x ", training.cols(), ", expected ",
                     mdp.num_states, " x ", mdp.num_actions, " (Taxi states x actions)"));
  }
  if (!training.allFinite()) return absl::InvalidArgumentError("reward: has non-finite entries");

  EvaluationResult result;
  result.iterations = RecordedIterations(options.iterations, options.eval_every);
  result.metrics = {{"return", {}, {}}, {"discounted", {}, {}}, {"kl", {}, {}}};
  AddTaxiReferences(c, result);
  const size_t n = result.iterations.size();
  const int32_t runs =
      options.learner == FiniteLearner::kValueIteration ? 1 : options.runs;

  for (int32_t run = 0; run < runs; ++run) {
    const uint64_t seed = options.seed + static_cast<uint64_t>(run);
    result.seeds.push_back(seed);
    Vector ret(n), disc(n), kl(n);
    if (options.learner == FiniteLearner::kValueIteration) {
      // The policy is zero on the absorbing state's row of `training` only
      // through mdp's transitions; entering it ends the episode, so its
      // value is 0 whatever the table says there.
      Vector v = Vector::Zero(mdp.num_states);
      size_t next = 0;
      for (int32_t sweep = 0; sweep <= options.iterations; ++sweep) {
        Matrix q = training;
        for (int32_t s = 0; s < mdp.num_states; ++s) {
          for (int32_t a = 0; a < mdp.num_actions; ++a) {
            double ev = 0.0;
            for (const auto& [sp, p] : mdp.transitions[static_cast<size_t>(s) * mdp.num_actions + a]) {
              ev += p * v(sp);
            }
            q(s, a) += mdp.gamma * ev;
          }
        }
        if (mdp.absorbing_state >= 0) q.row(mdp.absorbing_state).setZero();
        if (next < n && result.iterations[next] == sweep) {
          const Matrix pi = sweep == 0 ? UniformPolicy(mdp.num_states, mdp.num_actions)
                                       : GreedyTable(q);
          CRIRL_ASSIGN_OR_RETURN(TaxiPoint p, TaxiMetrics(c, pi));
          // A deterministic policy that leaves an expert action out has
          // KL = +inf; mix in 1e-6 of the uniform policy so the metric stays
          // a (large) finite number.
          if (!std::isfinite(p.kl)) {
            const Matrix mixed =
                (1.0 - 1e-6) * pi + 1e-6 * UniformPolicy(mdp.num_states, mdp.num_actions);
            CRIRL_ASSIGN_OR_RETURN(TaxiPoint pm, TaxiMetrics(c, mixed));
            p.kl = pm.kl;
          }
          ret(next) = p.undiscounted;
          disc(next) = p.discounted;
          kl(next) = p.kl;
          ++next;
        }
        // V_{n+1} = max_a Q_{n+1}: the Q of the next sweep uses this V.
        v = q.rowwise().maxCoeff();
        CRIRL_RETURN_IF_ERROR(ReportProgress(
            progress, {"value_iteration", static_cast<double>(sweep) / options.iterations, ""}));
      }
    } else {
      CRIRL_ASSIGN_OR_RETURN(BoltzmannPolicy policy,
                             BoltzmannPolicy::Create(options.learner_features.size() > 0
                                                         ? options.learner_features
                                                         : c.expert.features,
                                                     mdp.num_actions, 0.0));
      const FinitePolicyGradientOptions po{
          .estimator = options.learner == FiniteLearner::kGpomdp ? GradientEstimator::kGpomdp
                                                                 : GradientEstimator::kReinforce,
          .iterations = options.iterations,
          .episodes_per_iteration = options.episodes_per_iteration,
          .learning_rate = options.learning_rate,
          .adam_bias_correction = options.adam_bias_correction,
          .seed = seed,
          .eval_every = options.eval_every};
      CRIRL_ASSIGN_OR_RETURN(
          FinitePolicyGradientResult r,
          TrainFinitePolicyGradient(mdp, training, policy, &c.expert.policy, po,
                                    SubProgress(progress, static_cast<double>(run) / runs,
                                                static_cast<double>(run + 1) / runs)));
      if (r.curve.size() != n) {
        return absl::InternalError(absl::StrCat("learner recorded ", r.curve.size(),
                                                " points, expected ", n));
      }
      for (size_t i = 0; i < n; ++i) {
        ret(i) = r.curve[i].true_return.undiscounted;
        disc(i) = r.curve[i].true_return.discounted;
        kl(i) = r.curve[i].kl_to_expert;
      }
    }
    result.metrics[0].runs.push_back(ret);
    result.metrics[1].runs.push_back(disc);
    result.metrics[2].runs.push_back(kl);
    auto speed = MeasureLearningSpeed(result.iterations, ret, c.uniform_return,
                                      *result.Reference("expert_return"), options.speed_fraction);
    if (speed.ok()) result.speed.push_back(*speed);
  }
  CRIRL_RETURN_IF_ERROR(Summarise(result));
  return result;
}

absl::StatusOr<EvaluationResult> EvaluateTaxiPolicy(ConstMatrixRef policy,
                                                    const TaxiEvaluationOptions& options) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  CRIRL_ASSIGN_OR_RETURN(TaxiContext c, MakeTaxiContext(options));
  const FiniteMdp& mdp = c.expert.mdp;
  if (policy.rows() != mdp.num_states || policy.cols() != mdp.num_actions) {
    return absl::InvalidArgumentError(
        absl::StrCat("policy: is ", policy.rows(), " x ", policy.cols(), ", expected ",
                     mdp.num_states, " x ", mdp.num_actions));
  }
  CRIRL_ASSIGN_OR_RETURN(TaxiPoint p, TaxiMetrics(c, policy));
  if (!std::isfinite(p.kl)) {
    // A policy that never takes an action the expert takes (e.g. LPAL's
    // deterministic one) has KL = +inf: report it for the policy mixed with
    // 1e-6 of the uniform one, a large finite number.
    const Matrix mixed = (1.0 - 1e-6) * Matrix(policy) +
                         1e-6 * UniformPolicy(mdp.num_states, mdp.num_actions);
    CRIRL_ASSIGN_OR_RETURN(TaxiPoint pm, TaxiMetrics(c, mixed));
    p.kl = pm.kl;
  }
  EvaluationResult result;
  result.iterations = {0};
  result.seeds = {options.seed};
  AddTaxiReferences(c, result);
  result.metrics = {{"return", {Vector::Constant(1, p.undiscounted)}, {}},
                    {"discounted", {Vector::Constant(1, p.discounted)}, {}},
                    {"kl", {Vector::Constant(1, p.kl)}, {}}};
  CRIRL_RETURN_IF_ERROR(Summarise(result));
  return result;
}

absl::Status LqgEvaluationOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(learner.Validate());
  if (runs < 1) return absl::InvalidArgumentError(absl::StrCat("runs: must be >= 1, got ", runs));
  if (record_every < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("record_every: must be >= 1, got ", record_every));
  }
  return absl::OkStatus();
}

absl::StatusOr<EvaluationResult> EvaluateLqgReward(const lqg::LqgSpec& spec,
                                                   const BatchReward& reward,
                                                   const LqgEvaluationOptions& options,
                                                   const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  if (!reward) return absl::InvalidArgumentError("reward: empty callback");
  EvaluationResult result;
  result.iterations = RecordedIterations(options.learner.iterations, options.record_every);
  result.metrics = {{"k", {}, {}}, {"return", {}, {}}, {"gain_error", {}, {}}};
  const size_t n = result.iterations.size();
  for (int32_t run = 0; run < options.runs; ++run) {
    LqgPolicyGradientOptions lo = options.learner;
    lo.seed = options.seed + static_cast<uint64_t>(run);
    result.seeds.push_back(lo.seed);
    CRIRL_ASSIGN_OR_RETURN(
        LqgPolicyGradientResult r,
        TrainLqgPolicyGradient(spec, reward, lo,
                               SubProgress(progress, static_cast<double>(run) / options.runs,
                                           static_cast<double>(run + 1) / options.runs)));
    if (run == 0) {
      result.reference = {{"optimal_gain", r.optimal_gain(0, 0)},
                          {"optimal_return", r.optimal_return}};
    }
    Vector k(n), ret(n), err(n);
    for (size_t i = 0; i < n; ++i) {
      const size_t at = static_cast<size_t>(result.iterations[i]);
      if (at >= r.curve.size()) return absl::InternalError("LQG learner curve too short");
      k(i) = r.curve[at].gain(0, 0);
      ret(i) = r.curve[at].expected_return;
      err(i) = r.curve[at].gain_error;
    }
    result.metrics[0].runs.push_back(k);
    result.metrics[1].runs.push_back(ret);
    result.metrics[2].runs.push_back(err);
    auto speed = MeasureLearningSpeed(result.iterations, ret, ret(0), r.optimal_return);
    if (speed.ok()) result.speed.push_back(*speed);
  }
  CRIRL_RETURN_IF_ERROR(Summarise(result));
  return result;
}

absl::Status CarEvaluationOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(fqi.Validate());
  if (runs < 1) return absl::InvalidArgumentError(absl::StrCat("runs: must be >= 1, got ", runs));
  return absl::OkStatus();
}

absl::StatusOr<CarEvaluationResult> EvaluateCarReward(
    const car_on_hill::CarOnHillSpec& spec, const car_on_hill::TransitionRewardFunction& reward,
    const CarEvaluationOptions& options, const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  if (!reward) return absl::InvalidArgumentError("reward: empty callback");
  CarEvaluationResult out;
  EvaluationResult& result = out.curves;
  for (int32_t i = 1; i <= options.fqi.fqi.iterations; ++i) result.iterations.push_back(i);
  result.metrics = {{"return", {}, {}}, {"success", {}, {}}, {"initial_return", {}, {}}};
  const size_t n = result.iterations.size();
  for (int32_t run = 0; run < options.runs; ++run) {
    car_on_hill::CarOnHillFqiOptions fo = options.fqi;
    fo.seed = options.seed + static_cast<uint64_t>(run);
    fo.fqi.seed = fo.seed;
    result.seeds.push_back(fo.seed);
    CRIRL_ASSIGN_OR_RETURN(
        car_on_hill::CarOnHillFqiResult r,
        car_on_hill::RunCarOnHillFqi(
            spec, reward, fo,
            SubProgress(progress, static_cast<double>(run) / options.runs,
                        static_cast<double>(run + 1) / options.runs)));
    if (r.average_return.size() != n) return absl::InternalError("FQI curve of the wrong length");
    Vector ret(n), succ(n), init(n);
    for (size_t i = 0; i < n; ++i) {
      ret(i) = r.average_return[i];
      succ(i) = r.success_fraction[i];
      init(i) = r.initial_state_return[i];
    }
    result.metrics[0].runs.push_back(ret);
    result.metrics[1].runs.push_back(succ);
    result.metrics[2].runs.push_back(init);
    out.trajectories.push_back(r.greedy_trajectory);
  }
  CRIRL_RETURN_IF_ERROR(Summarise(result));
  return out;
}

BatchReward KnnBatchReward(KnnRewardModel model) {
  return [model = std::move(model)](ConstMatrixRef states,
                                    ConstMatrixRef actions) -> absl::StatusOr<Vector> {
    return model.Evaluate(states, actions);
  };
}

car_on_hill::TransitionRewardFunction KnnTransitionReward(KnnRewardModel model) {
  return [model = std::move(model)](ConstMatrixRef states, ConstMatrixRef actions,
                                    ConstMatrixRef next_states) -> absl::StatusOr<Vector> {
    if (next_states.rows() != states.rows() || next_states.cols() != 2) {
      return absl::InvalidArgumentError(absl::StrCat(
          "next_states: ", next_states.rows(), " x ", next_states.cols(), ", expected ",
          states.rows(), " x 2 (p, v)"));
    }
    // The goal (+1 region) is the absorbing state the expert's terminated
    // episodes entered; the other terminal states are outside the data.
    std::vector<TransitionEnd> ends(static_cast<size_t>(states.rows()));
    for (Eigen::Index i = 0; i < states.rows(); ++i) {
      const car_on_hill::State next{next_states(i, 0), next_states(i, 1)};
      ends[static_cast<size_t>(i)] =
          !car_on_hill::IsTerminal(next)        ? TransitionEnd::kContinues
          : car_on_hill::Reward(next) > 0.0     ? TransitionEnd::kAbsorbing
                                                : TransitionEnd::kOtherTerminal;
    }
    return model.EvaluateTransitions(states, actions, ends);
  };
}

}  // namespace crirl::eval
