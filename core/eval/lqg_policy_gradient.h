// Forward-RL evaluation of a reward on the LQG (thesis 5.3.1): train the
// Gaussian policy a ~ N(K s, sigma^2 I) (eq. 5.3) by policy gradient with
// Adam on a TRAINING reward given as a batch callback, and record per
// iteration the gain K, its exact expected return on the TRUE LQG reward
// (lqg::ExpectedReturn, closed form) and ||K - K*||_F (K* = lqg::OptimalGain).
//
// Thesis 5.3.1 settings (the defaults): REINFORCE with Adam (learning rate
// 0.002), 100 trajectories per iteration, 600 iterations, k0 = -0.2. The
// horizon (100) and gamma (0.99) are the LqgSpec's. The learner's policy
// variance is the expert's, sigma^2 in {1, 0.01} (5.3: "REINFORCE using a
// Gaussian policy with two different variances"); the default is 0.01.
#ifndef CRIRL_CORE_EVAL_LQG_POLICY_GRADIENT_H_
#define CRIRL_CORE_EVAL_LQG_POLICY_GRADIENT_H_

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/continuous/gaussian_policy.h"
#include "core/envs/lqg.h"
#include "core/eval/policy_gradient.h"

namespace crirl::eval {

// Rewards of a batch of samples: states num_samples x state_dim, actions
// num_samples x action_dim (row j = sample j) -> num_samples rewards. The
// actions passed are the ones the Gaussian policy sampled, before the
// environment's clipping (as recorded by lqg::SampleEpisodes and by the
// expert data CR-IRL learns from); a callback that wants the applied action
// clips it itself, as LqgTrueReward does.
using BatchReward =
    std::function<absl::StatusOr<Vector>(ConstMatrixRef states, ConstMatrixRef actions)>;

// The true LQG reward -s^T Q s - clip(a)^T R clip(a) (lqg::Reward) as a
// BatchReward. InvalidArgument from the callback on shape mismatch.
BatchReward LqgTrueReward(const lqg::LqgSpec& spec);

struct LqgPolicyGradientOptions {
  GradientEstimator estimator = GradientEstimator::kReinforce;  // thesis 5.3.1
  int32_t iterations = 600;
  int32_t episodes_per_iteration = 100;
  double learning_rate = 0.002;
  bool adam_bias_correction = true;  // AdamOptions::bias_correction
  // Initial gain, action_dim x state_dim; empty = -0.2 I (k0 = -0.2 in 1D).
  Matrix k0;
  double policy_variance = 0.01;  // sigma^2, Sigma = sigma^2 I
  // kDiagonal: K = diag(k), the 2D-LQG policy class (5.4).
  GainStructure structure = GainStructure::kFull;
  uint64_t seed = 1;
  absl::Status Validate() const;
};

struct LqgIterationRecord {
  int32_t iteration = 0;   // K after `iteration` updates
  Matrix gain;             // K
  double expected_return = 0.0;  // exact, true reward, lqg::ExpectedReturn
  double gain_error = 0.0;       // ||K - K*||_F
  // Mean sampled discounted training return of this iteration's batch and
  // the norm of its gradient; NaN for the final record.
  double sampled_training_return = 0.0;
  double gradient_norm = 0.0;
};

struct LqgPolicyGradientResult {
  std::vector<LqgIterationRecord> curve;  // iterations 0..iterations
  Matrix optimal_gain;                    // K*
  double optimal_return = 0.0;            // ExpectedReturn(K*, Sigma)
  Vector theta;                           // final policy parameters
};

// Trains from options.k0 on `training_reward`. Episodes from
// lqg::SampleEpisodes (per-iteration seeds from one std::mt19937_64(seed)).
// InvalidArgument on bad spec/options/shapes or a reward of the wrong size;
// errors of the callback are returned as they are; FailedPrecondition if
// the gradient overflows; CancelledError if `progress` asks to stop.
absl::StatusOr<LqgPolicyGradientResult> TrainLqgPolicyGradient(
    const lqg::LqgSpec& spec, const BatchReward& training_reward,
    const LqgPolicyGradientOptions& options, const ProgressCallback& progress = {});

}  // namespace crirl::eval

#endif  // CRIRL_CORE_EVAL_LQG_POLICY_GRADIENT_H_
