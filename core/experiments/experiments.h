// The thesis chapter-5 experiments as drivers that return tables and curves
// (no I/O; client/cli/experiment.cc writes them as CSV, SVG and markdown).
//
//   RunTaxiExperiment  5.2.1: learning curves of REINFORCE on the rewards of
//                      each method, eps in {0, 0.1}, model-free and
//                      model-based ECO-R (Fig. 5.3-5.6), and the final
//                      return / KL against the number of expert trajectories
//                      (Fig. 5.8-5.9).
//   RunLqgExperiment   5.3: gradient and Hessian of each recovered reward at
//                      the expert's parameter (Tables 5.2-5.3), REINFORCE
//                      parameter / return curves (Fig. 5.11-5.12),
//                      sensitivity to the number of trajectories (Fig. 5.13)
//                      and to the kNN neighbours with / without penalty
//                      (Fig. 5.14).
//   RunCarExperiment   5.4.1: FQI curves for eps in {0, 0.1, 0.2} (Fig. 5.20)
//                      and greedy trajectories (Fig. 5.21).
//
// Methods are values of the enum Method; each experiment takes a list of
// them and keeps one producer per method (method -> reward or policy from
// the expert data), so an IRL baseline of core/baselines/ joins as one enum
// value and one producer. MethodName() is the display name used in figures,
// tables and check names. The drivers live in taxi_experiment.cc,
// lqg_experiment.cc and car_experiment.cc.
#ifndef CRIRL_CORE_EXPERIMENTS_EXPERIMENTS_H_
#define CRIRL_CORE_EXPERIMENTS_EXPERIMENTS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/continuous_dataset.h"
#include "core/envs/lqg.h"
#include "core/eval/evaluate.h"
#include "core/eval/lqg_policy_gradient.h"

namespace crirl::eval {

enum class Method {
  kTrueReward,  // the environment's own reward
  kCrIrl,       // CR-IRL (Alg. 4.1)
  kAdvantage,   // the expert's advantage function on the true reward
  kBc,          // behavioural cloning (a policy, evaluated as it is)
  kMaxEntIrl,   // ME-IRL on the ECO-R features
  kLpal,        // LPAL on the ECO-R features (a policy)
  kPvf,         // proto-value functions + tr-heu
  kGirlAbsVal,  // GIRL with |s|, |a| features (LQG)
  kGirlSquare,  // GIRL with s^2, a^2 features (LQG)
};
// "true reward", "CR-IRL", "advantage", "BC", "ME-IRL", "LPAL", "PVF",
// "GIRL-abs-val", "GIRL-square".
const char* MethodName(Method method);
// The method whose MethodName is `name`; InvalidArgument naming `methods`
// otherwise.
absl::StatusOr<Method> ParseMethod(std::string_view name);
// Every method of the Taxi experiment (5.2.1), in figure order.
std::vector<Method> TaxiMethods();
// Every method of the LQG experiment (5.3), in table order.
std::vector<Method> LqgMethods();

// Learner results kept across invocations, so that an interrupted
// full-count experiment resumes where it stopped (client/cli/experiment.cc
// keeps them as one JSON file each under the output directory). The key
// names the experiment, every setting the result depends on and the unit
// of work (method, eps, ECO-R mode, data set, seeds), so a result is reused
// only by a run that would compute it again identically (with the same
// binary). Load: nullopt when absent or unreadable (the unit is recomputed);
// a Store failure ends the experiment.
class RunCache {
 public:
  virtual ~RunCache() = default;
  virtual std::optional<EvaluationResult> Load(const std::string& key) = 0;
  virtual absl::Status Store(const std::string& key, const EvaluationResult& result) = 0;
};

// One line of a figure: mean and 95% interval at each x.
struct Series {
  std::string label;
  std::vector<double> x;
  std::vector<double> mean, lower, upper;
  // Dashed in plots (Fig. 5.14's unpenalised rewards).
  bool dashed = false;
};

struct ExperimentFigure {
  std::string id;      // file stem, e.g. "fig5_3_eps0"
  std::string title;   // e.g. "Fig. 5.3 (eps = 0): Taxi average return"
  std::string x_label, y_label;
  std::vector<Series> series;
  std::string thesis_claim;  // what the thesis says of this figure
};

struct ExperimentTable {
  std::string id;      // file stem, e.g. "table5_2"
  std::string title;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

struct ExperimentReport {
  std::string name;  // taxi | lqg | car
  std::vector<ExperimentFigure> figures;
  std::vector<ExperimentTable> tables;
  // Scalar outcomes named "<figure>.<method>.<what>" for assertions
  // (e.g. "fig5_3_eps0.CR-IRL.speed").
  std::vector<std::pair<std::string, double>> checks;
  std::vector<std::string> notes;  // settings used and deviations
  std::vector<uint64_t> seeds;
};

struct TaxiExperimentOptions {
  int32_t runs = 40;            // thesis 5.2.1
  int32_t iterations = 1000;
  int32_t eval_every = 10;
  int32_t expert_episodes = 100;
  std::vector<double> eps = {0.0, 0.1};
  bool model_based = true;      // also Fig. 5.5-5.6
  // Methods to run (a subset of TaxiMethods(), in figure order). ME-IRL's
  // soft value iterations make it and LPAL the slowest methods (minutes on
  // Taxi), so the quick variant omits them and PVF; the unit test covers them.
  std::vector<Method> methods = TaxiMethods();
  // Independent expert data sets (seeds seed, seed + 1, ...); each
  // data-dependent method is learned on each and evaluated with `runs`
  // learner seeds, so its curves aggregate datasets x runs runs. The
  // data-independent ones (true reward, advantage) use datasets x runs
  // learner seeds directly.
  int32_t datasets = 1;
  // The learner's Adam: standard (bias-corrected) or the thesis authors'.
  bool adam_bias_correction = true;
  // Iterations at which the taxi_checkpoints table reports the return
  // (those beyond `iterations` are skipped).
  std::vector<int32_t> checkpoints = {30, 100, 300};
  // Fig. 5.8-5.9: counts of expert trajectories (empty = skip); each point is
  // the return / KL after sensitivity_iterations of REINFORCE.
  // (Thesis: 40 runs x 1000 iterations; ~40 ms per iteration here, so the
  // sensitivity sweep uses fewer iterations.)
  std::vector<int32_t> trajectory_counts = {10, 50, 100, 200};
  int32_t sensitivity_iterations = 200;
  uint64_t seed = 1;
  // Borrowed; null = no caching. Units: one method's learner runs on one
  // data set (Fig. 5.3-5.6).
  RunCache* cache = nullptr;
  absl::Status Validate() const;
};
// The quick variant (about a minute on this machine).
TaxiExperimentOptions QuickTaxiExperiment();

struct LqgExperimentOptions {
  int32_t runs = 40;
  int32_t iterations = 600;     // thesis 5.3.1
  int32_t record_every = 10;
  int32_t expert_episodes = 20; // thesis 5.3
  std::vector<double> sigma2 = {1.0, 0.01};
  int32_t table_repeats = 10;   // datasets for the Table 5.2-5.3 mean +- std
  std::vector<int32_t> trajectory_counts = {5, 10, 20, 50};  // Fig. 5.13
  std::vector<int32_t> neighbours = {1, 5, 50};              // Fig. 5.14: 1NN .. 50NN
  int32_t sensitivity_runs = 3;
  bool adam_bias_correction = true;  // the learner's Adam (see Taxi)
  uint64_t seed = 1;
  // Borrowed; null = no caching. Units: one reward's learner runs per
  // sigma^2 (Fig. 5.11-5.12).
  RunCache* cache = nullptr;
  absl::Status Validate() const;
};
LqgExperimentOptions QuickLqgExperiment();

// The value-estimate study of the continuous shaping step (issue 11, 1D
// LQG): for each sigma^2 and each of `datasets` expert data sets (seeds
// seed, seed + 1, ...; `expert_episodes` trajectories of the optimal gain),
// CR-IRL (tr-proj, penalised kNN extension) with each V estimator, then
// REINFORCE from k0 = -0.2 (thesis 5.3.1 settings, learner variance =
// sigma^2) with `runs` learner seeds shared by every reward of the data set
// (paired with the true reward's). Reports |k - k*| after each checkpoint.
struct LqgValueStudyOptions {
  int32_t datasets = 20;
  std::vector<double> sigma2 = {1.0, 0.01};
  int32_t expert_episodes = 20;
  int32_t runs = 1;
  std::vector<int32_t> checkpoints = {100, 600};  // increasing; the last = iterations
  bool adam_bias_correction = true;
  uint64_t seed = 11;
  // The return landscape J_psi(k) of every reward (true reward included) on
  // the grid k = -1.2, -1.15, ..., 0 by Monte Carlo over this many episodes
  // with common random numbers (0 = skip): where its maximiser lies and
  // which way it slopes at k0 = -0.2, next to where the learner went.
  int32_t landscape_episodes = 200;
  // Non-empty: the generalisation study of issue 23 instead (`crirl
  // experiment lqg-generalize`): one CR-IRL reward per method (default V
  // estimator), each with its held-out diagnostic (holdout_folds folds), and
  // the table lqg_generalize: the fraction of data sets within the true
  // reward's |k - k*| + 0.05 at each checkpoint, the number moving away from
  // k*, and the diagnostic's verdict against that outcome.
  std::vector<Generalization> generalize;
  int32_t holdout_folds = 2;
  absl::Status Validate() const;
};
LqgValueStudyOptions QuickLqgValueStudy();

struct CarExperimentOptions {
  int32_t runs = 5;             // thesis: not stated for Fig. 5.20
  int32_t expert_episodes = 20; // N = 20 (thesis 5.4)
  std::vector<double> eps = {0.0, 0.1, 0.2};
  int32_t fqi_iterations = 20;
  int32_t random_episodes = 1000;
  int32_t num_trees = 50;
  int32_t expert_grid = 301;    // DpExpert grid (car_on_hill.h)
  uint64_t seed = 1;
  // CR-IRL's and BC's policy model. Thesis 5.4 (eq. 5.8): the Gaussian RBF
  // policy, 40 x 40 centres on [-4, 4] x [-3, 3], delta 0.01, sigma^2 0.01;
  // kGaussianLinear is a ~ N(K s, 1) over (p, v), the model of the earlier
  // runs (docs/results.md).
  ContinuousPolicyModel policy = ContinuousPolicyModel::kGaussianRbf;
  int32_t rbf_centres_per_dim = 40;
  double rbf_width = 0.01;
  double rbf_variance = 0.01;
  // Ridge of the behavioural cloning fit (B.7): delta = 0.01 makes the
  // 1600 features nearly collinear, their normal equations singular.
  double rbf_bc_ridge = 1e-6;
  // FQI's reward from CR-IRL's (issue 23): the kNN extension, by default the
  // thesis authors' penalised mix of 5.3.3 (0.5 x the kernel mean of the
  // min-max scaled reward over 5 neighbours + 0.5 x the density term over 5
  // neighbours / its maximum over D, bandwidths 4 before the generalize
  // method's scaling below), and one CR-IRL curve per (generalize method,
  // absorbing-state rule) (core/absorbing_reward.h), labelled "CR-IRL" when
  // there is one of each, otherwise "CR-IRL (<method>)", "CR-IRL (<rule>)"
  // or "CR-IRL (<method>, <rule>)" naming what varies.
  KnnRewardOptions knn = {.num_neighbors = 5, .penalty = {.enabled = true}};
  // CR-IRL's generalize method(s) (core/steps/generalization.h), one solve
  // and one set of curves each. Default: the solver's default, scaled-knn
  // (the extension's bandwidths from the data; measured on Car in
  // docs/results.md, "Car on the Hill with the scaled extension");
  // kNone is the thesis's extension (bandwidths 4).
  std::vector<Generalization> generalize = {Generalization::kScaledExtension};
  std::vector<AbsorbingRule> absorbing = {AbsorbingRule::kBest};
  double absorbing_margin = 1.0;  // AbsorbingRewardOptions::margin (kBest)
  // The true reward's FQI curve (the same for every eps and generalize
  // method); false leaves it out (its series, table row and checks), for
  // studies that add CR-IRL runs to a true-reward curve measured before.
  bool true_reward = true;
  absl::Status Validate() const;
};
CarExperimentOptions QuickCarExperiment();
// The continuous CR-IRL options of the Car experiment's solve: its policy
// model, kNN extension and the first generalize method, absorbing rule kNone
// (the experiment derives each rule's terminal rewards from one solve).
ContinuousCrIrlOptions CarSolveOptions(const CarExperimentOptions& options);

// Building blocks of the LQG tables, exposed for tests.
//
// The expert's advantage A(s, a) = Q^k(s, a) - V^k(s) of the 1D LQG under
// the Gaussian policy a ~ N(k s, sigma2), in closed form for the linear
// dynamics without clipping: with P = (q + r k^2) / (1 - gamma (a + b k)^2),
//   Q(s, a) = -q s^2 - r a^2 - gamma P (a_ s + b a)^2 - c,
//   V(s)    = -q s^2 - r (k^2 s^2 + sigma2) - gamma P ((a_ + b k)^2 s^2 + b^2 sigma2) - c.
// Precondition: a 1D spec with gamma (a + b k)^2 < 1.
BatchReward LqgAdvantageReward(const lqg::LqgSpec& spec, double k, double sigma2);

struct GradientHessianEstimate {
  double gradient = 0.0, gradient_std = 0.0;  // mean and std of per-episode terms
  double hessian = 0.0, hessian_std = 0.0;
  // G(PO)MDP with the optimal time-variant baseline (EstimateGradient, the
  // estimator GIRL minimises) and its standard error.
  double gradient_gpomdp = 0.0, gradient_gpomdp_se = 0.0;
};
// Likelihood-ratio estimates of dJ/dk and d^2J/dk^2 of the 1D Gaussian
// policy a ~ N(k s, sigma2) from episodes drawn with gain k, under
// `reward` (min-max scaled to [0, 1] over the samples when
// scale_to_unit), per episode (eq. 2.36 / 2.39 without baseline):
//   G_t = sum_{t'<=t} (a_t' - k s_t') s_t' / sigma2,
//   g = sum_t gamma^t r_t G_t,  h = sum_t gamma^t r_t (G_t^2 - sum_{t'<=t} s_t'^2 / sigma2).
// InvalidArgument for non-1D data or a reward callback error.
absl::StatusOr<GradientHessianEstimate> LqgGradientHessian(const ContinuousDataset& data,
                                                           const BatchReward& reward, double k,
                                                           double sigma2, bool scale_to_unit);

absl::StatusOr<ExperimentReport> RunTaxiExperiment(const TaxiExperimentOptions& options,
                                                   const ProgressCallback& progress = {});
absl::StatusOr<ExperimentReport> RunLqgExperiment(const LqgExperimentOptions& options,
                                                  const ProgressCallback& progress = {});
absl::StatusOr<ExperimentReport> RunLqgValueStudy(const LqgValueStudyOptions& options,
                                                  const ProgressCallback& progress = {});
absl::StatusOr<ExperimentReport> RunCarExperiment(const CarExperimentOptions& options,
                                                  const ProgressCallback& progress = {});

}  // namespace crirl::eval

#endif  // CRIRL_CORE_EXPERIMENTS_EXPERIMENTS_H_
