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
// Methods are entries of a table of "producers" (name -> reward or policy
// from the expert data), so the IRL baselines of core/baselines/ join as one
// entry each.
#ifndef CRIRL_CORE_EXPERIMENTS_EXPERIMENTS_H_
#define CRIRL_CORE_EXPERIMENTS_EXPERIMENTS_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/continuous_dataset.h"
#include "core/envs/lqg.h"
#include "core/eval/lqg_policy_gradient.h"
#include "core/progress.h"
#include "core/types.h"

namespace crirl::eval {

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
  // ME-IRL and LPAL (core/baselines/): ME-IRL's soft value iterations make
  // them the slowest methods (minutes on Taxi), so the quick variant omits
  // them; the unit test covers them.
  bool include_baselines = true;
  // Fig. 5.8-5.9: counts of expert trajectories (empty = skip); each point is
  // the return / KL after sensitivity_iterations of REINFORCE.
  // (Thesis: 40 runs x 1000 iterations; ~40 ms per iteration here, so the
  // sensitivity sweep uses fewer iterations.)
  std::vector<int32_t> trajectory_counts = {10, 50, 100, 200};
  int32_t sensitivity_iterations = 200;
  uint64_t seed = 1;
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
  uint64_t seed = 1;
  absl::Status Validate() const;
};
LqgExperimentOptions QuickLqgExperiment();

struct CarExperimentOptions {
  int32_t runs = 5;             // thesis: not stated for Fig. 5.20
  int32_t expert_episodes = 20; // N = 20 (thesis 5.4)
  std::vector<double> eps = {0.0, 0.1, 0.2};
  int32_t fqi_iterations = 20;
  int32_t random_episodes = 1000;
  int32_t num_trees = 50;
  int32_t expert_grid = 301;    // DpExpert grid (car_on_hill.h)
  uint64_t seed = 1;
  absl::Status Validate() const;
};
CarExperimentOptions QuickCarExperiment();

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
absl::StatusOr<ExperimentReport> RunCarExperiment(const CarExperimentOptions& options,
                                                  const ProgressCallback& progress = {});

}  // namespace crirl::eval

#endif  // CRIRL_CORE_EXPERIMENTS_EXPERIMENTS_H_
