// The reward evaluator (issue 5, thesis 5.1): train a policy by forward RL on
// a reward under evaluation, over several independent runs, and measure at
// each recorded iteration how good the policy is on the TRUE reward of the
// environment. Per-run curves plus their pointwise mean and 95% Student-t
// interval (metrics.h), with the seeds used, so a caller can print them.
//
//   EvaluateTaxiReward  Taxi (5.2.1): REINFORCE / G(PO)MDP + Adam on a reward
//                       table (finite_policy_gradient.h), or value iteration
//                       on it (a deterministic curve over Bellman sweeps).
//   EvaluateLqgReward   1D/nD LQG (5.3.1): REINFORCE / G(PO)MDP on a
//                       BatchReward (lqg_policy_gradient.h).
//   EvaluateCarReward   Car on the Hill (5.4.1): FQI with extra-trees on a
//                       TransitionRewardFunction (car_on_hill_fqi.h).
//
// No I/O. Run r uses seed options.seed + r (for every random source of that
// run), so any run can be reproduced alone.
#ifndef CRIRL_CORE_EVAL_EVALUATE_H_
#define CRIRL_CORE_EVAL_EVALUATE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/continuous/knn_reward.h"
#include "core/envs/car_on_hill.h"
#include "core/envs/lqg.h"
#include "core/eval/car_on_hill_fqi.h"
#include "core/eval/lqg_policy_gradient.h"
#include "core/eval/metrics.h"
#include "core/eval/policy_gradient.h"

namespace crirl::eval {

// One measured quantity over runs: runs[r](i) at iterations[i].
struct MetricCurves {
  std::string name;            // e.g. "return", "kl", "k", "gain_error"
  std::vector<Vector> runs;    // one per run, all of size iterations.size()
  CurveSummary summary;        // AggregateCurves(runs)
};

struct EvaluationResult {
  std::vector<int32_t> iterations;     // shared x axis, increasing
  std::vector<MetricCurves> metrics;   // in a fixed order per environment
  std::vector<uint64_t> seeds;         // seed of run r
  // Reference values of the environment (names per function below).
  std::vector<std::pair<std::string, double>> reference;
  // Learning speed of each run on the "return" metric (iterations to reach
  // speed_fraction of the way from the run's first point to the expert's
  // reference), when the environment defines an expert reference.
  std::vector<LearningSpeed> speed;
  // Finds a metric by name (nullptr if absent).
  const MetricCurves* Find(std::string_view name) const;
  // Reference value by name (nullopt if absent).
  std::optional<double> Reference(std::string_view name) const;
};

enum class FiniteLearner { kReinforce, kGpomdp, kValueIteration };
std::string_view FiniteLearnerName(FiniteLearner learner);  // reinforce|gpomdp|value-iteration
absl::StatusOr<FiniteLearner> ParseFiniteLearner(std::string_view name);

struct TaxiEvaluationOptions {
  FiniteLearner learner = FiniteLearner::kReinforce;
  int32_t runs = 40;             // thesis 5.2.1
  int32_t iterations = 1000;     // policy-gradient updates / VI sweeps
  int32_t episodes_per_iteration = 100;
  double learning_rate = 0.008;  // Adam (thesis 5.2.1)
  bool adam_bias_correction = true;  // false = the thesis authors' Adam
  // The learner's state features (taxi::kNumStates rows); empty = the
  // thesis encoding taxi::Features().
  Matrix learner_features;
  int32_t eval_every = 10;       // curve points at 0, e, 2e, ... and the last
  uint64_t seed = 1;
  // The expert whose policy the KL metric compares against and whose exact
  // return normalises the learning speed: the thesis's eps-Boltzmann Taxi
  // expert with this eps (taxi_expert.h).
  double expert_eps = 0.0;
  double speed_fraction = 0.9;
  absl::Status Validate() const;
};

// Trains the eps = 0 Boltzmann policy over the Taxi features (thesis 5.2.1)
// on `reward` (taxi::kNumStates x taxi::kNumActions; nullptr = the true Taxi
// reward) and records, exactly (no sampling), metrics
//   "return"     undiscounted expected return over the 100-step horizon on
//                the true reward,
//   "discounted" the same, discounted (gamma 0.99),
//   "kl"         KL(expert || learned), eq. (4.2).
// Value iteration: curve point n is the greedy policy of V_n (n Bellman
// sweeps of the training reward from V_0 = 0; n = 0 is the uniform policy);
// deterministic, so all runs coincide (runs is forced to 1).
// References: "expert_return", "optimal_return", "uniform_return" (same
// horizon, undiscounted). InvalidArgument on bad options / reward shape;
// errors of the learner as they are.
absl::StatusOr<EvaluationResult> EvaluateTaxiReward(const Matrix* reward,
                                                    const TaxiEvaluationOptions& options,
                                                    const ProgressCallback& progress = {});

// The exact metrics of a fixed policy table (a producer that outputs a
// policy, e.g. BC or LPAL): the same metric names as EvaluateTaxiReward, one
// point (iteration 0), one "run". InvalidArgument on a bad shape.
absl::StatusOr<EvaluationResult> EvaluateTaxiPolicy(ConstMatrixRef policy,
                                                    const TaxiEvaluationOptions& options);

struct LqgEvaluationOptions {
  LqgPolicyGradientOptions learner;  // thesis 5.3.1 defaults
  int32_t runs = 40;
  int32_t record_every = 10;         // curve points 0, e, 2e, ... and the last
  uint64_t seed = 1;
  absl::Status Validate() const;
};

// Metrics "k" (K(0, 0), the 1D gain), "return" (exact discounted return
// on the true reward, lqg::ExpectedReturn), "gain_error" (||K - K*||_F).
// References "optimal_gain" (K*(0, 0)) and "optimal_return".
absl::StatusOr<EvaluationResult> EvaluateLqgReward(const lqg::LqgSpec& spec,
                                                   const BatchReward& reward,
                                                   const LqgEvaluationOptions& options,
                                                   const ProgressCallback& progress = {});

struct CarEvaluationOptions {
  car_on_hill::CarOnHillFqiOptions fqi;  // thesis 5.4 defaults
  int32_t runs = 10;
  uint64_t seed = 1;
  absl::Status Validate() const;
};

struct CarEvaluationResult {
  // Metrics "return" (true discounted return averaged over the evaluation
  // initial states), "success" (fraction reaching the +1 region),
  // "initial_return" (from s0); iterations 1..fqi.iterations.
  EvaluationResult curves;
  // Per run, the final greedy trajectory from s0 (Fig. 5.21).
  std::vector<ContinuousEpisode> trajectories;
};

absl::StatusOr<CarEvaluationResult> EvaluateCarReward(
    const car_on_hill::CarOnHillSpec& spec, const car_on_hill::TransitionRewardFunction& reward,
    const CarEvaluationOptions& options, const ProgressCallback& progress = {});

// A kNN reward model over (state, action) as the LQG learner's BatchReward
// (the sampled, unclipped action, as CR-IRL learned from). InvalidArgument
// from the callback if the dimensions differ from the model's.
BatchReward KnnBatchReward(KnnRewardModel model);

// A kNN reward model over (state, action) as a Car on the Hill transition
// reward: R(s, a) (CR-IRL's reward is over state-action pairs), with the
// model's terminal rewards (KnnTerminalRewards) for a next state that is
// terminal: entering the +1 region is entering the absorbing state the
// expert's episodes ended in, any other terminal state is outside the data.
// InvalidArgument when next_states is not states.rows() x 2.
car_on_hill::TransitionRewardFunction KnnTransitionReward(KnnRewardModel model);

}  // namespace crirl::eval

#endif  // CRIRL_CORE_EVAL_EVALUATE_H_
