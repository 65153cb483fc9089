#include "core/experiments/experiments.h"

#include <cmath>
#include <iostream>
#include <optional>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/envs/car_on_hill.h"
#include "core/envs/lqg.h"
#include "core/steps/generalization.h"
#include "tests/support/status_matchers.h"

namespace crirl::eval {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

double Check(const ExperimentReport& r, const std::string& name) {
  for (const auto& [k, v] : r.checks) {
    if (k == name) return v;
  }
  ADD_FAILURE() << "no check " << name;
  return NAN;
}

const ExperimentFigure* Figure(const ExperimentReport& r, const std::string& id) {
  for (const ExperimentFigure& f : r.figures) {
    if (f.id == id) return &f;
  }
  return nullptr;
}

// The likelihood-ratio gradient / Hessian estimator of the LQG tables
// against central finite differences of the exact return (closed form).
TEST(LqgGradientHessian, MatchesFiniteDifferencesOfTheExactReturn) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  const double k = -0.4, sigma2 = 1.0, h = 1e-3;
  lqg::SamplingOptions so;
  so.num_episodes = 40000;
  so.seed = 5;
  auto data = lqg::SampleEpisodes(spec, Matrix::Constant(1, 1, k), Matrix::Constant(1, 1, sigma2),
                                  so);
  ASSERT_TRUE(data.ok());
  auto est = LqgGradientHessian(*data, LqgTrueReward(spec), k, sigma2, false);
  ASSERT_TRUE(est.ok()) << est.status();
  auto J = [&](double kk) {
    return *lqg::ExpectedReturn(spec, Matrix::Constant(1, 1, kk), Matrix::Constant(1, 1, sigma2));
  };
  const double fd_grad = (J(k + h) - J(k - h)) / (2 * h);
  const double fd_hess = (J(k + h) - 2 * J(k) + J(k - h)) / (h * h);
  const double se_g = est->gradient_std / std::sqrt(40000.0);
  const double se_h = est->hessian_std / std::sqrt(40000.0);
  std::cout << "gradient " << est->gradient << " (se " << se_g << ") vs FD " << fd_grad
            << "; Hessian " << est->hessian << " (se " << se_h << ") vs FD " << fd_hess << "\n";
  // Measured (40000 episodes, seed 5): gradient -155.3 (se 8.0) vs FD
  // -156.4; Hessian -1144 (se 126) vs FD -1227. (4000 episodes gave
  // -205.7 +- 26.8: the no-baseline estimator needs many episodes.)
  EXPECT_NEAR(est->gradient, fd_grad, 4 * se_g);
  EXPECT_NEAR(est->gradient_gpomdp, fd_grad, 4 * est->gradient_gpomdp_se);
  EXPECT_LT(est->gradient_gpomdp_se, se_g);  // the baseline reduces the variance
  EXPECT_NEAR(est->hessian, fd_hess, 4 * se_h);
  // Not vacuous: the standard errors are small against the values.
  EXPECT_LT(se_g, 0.1 * std::abs(fd_grad));
  EXPECT_LT(se_h, 0.5 * std::abs(fd_hess));
}

TEST(LqgGradientHessian, RejectsTwoDimensionalData) {
  ContinuousDataset d;
  d.state_dim = 2;
  d.action_dim = 1;
  EXPECT_EQ(LqgGradientHessian(d, LqgTrueReward(lqg::Spec1D()), -0.5, 1.0, true).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// E_{a ~ N(k s, sigma2)} A(s, a) = 0 for every s: by 3-point Gauss-Hermite
// quadrature, exact for the quadratic A.
TEST(LqgAdvantage, HasZeroMeanUnderThePolicyAndMatchesTheBellmanEquation) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  const double k = -0.6, sigma2 = 0.5, sd = std::sqrt(sigma2);
  BatchReward adv = LqgAdvantageReward(spec, k, sigma2);
  Matrix s(3, 1), a(3, 1);
  for (double x : {-4.0, -1.0, 0.0, 2.5}) {
    s.setConstant(x);
    a << k * x - std::sqrt(3.0) * sd, k * x, k * x + std::sqrt(3.0) * sd;
    auto v = adv(s, a);
    ASSERT_TRUE(v.ok());
    const double mean = (*v)(0) / 6 + 2 * (*v)(1) / 3 + (*v)(2) / 6;
    EXPECT_NEAR(mean, 0.0, 1e-10 * (1 + std::abs((*v)(0))));
  }
  // A(s, a) - A(s, a') = Q(s, a) - Q(s, a') = r(s,a) - r(s,a') + gamma (V(s'_a) - V(s'_a')),
  // with V(s) = -P s^2 + const and P from the Lyapunov equation.
  const double m = 1 + k, P = (0.9 + 0.9 * k * k) / (1 - 0.99 * m * m);
  Matrix s2(2, 1), a2(2, 1);
  s2 << 1.5, 1.5;
  a2 << 0.3, -1.1;
  auto v = adv(s2, a2);
  ASSERT_TRUE(v.ok());
  auto q = [&](double x, double u) { return -0.9 * x * x - 0.9 * u * u - 0.99 * P * (x + u) * (x + u); };
  EXPECT_NEAR((*v)(0) - (*v)(1), q(1.5, 0.3) - q(1.5, -1.1), 1e-12);
  EXPECT_THAT(adv(Matrix::Zero(2, 2), a2).status(), StatusIs(absl::StatusCode::kInvalidArgument));
}

// A small Taxi experiment: eps 0.1, model-free ECO-R, a point every 10
// iterations, no sweep over trajectory counts.
TaxiExperimentOptions SmallTaxi(int32_t runs, int32_t iterations, int32_t expert_episodes) {
  return {.runs = runs,
          .iterations = iterations,
          .eval_every = 10,
          .expert_episodes = expert_episodes,
          .eps = {0.1},
          .model_based = false,
          .trajectory_counts = {}};
}

// The labels of the figure's series, in order.
std::vector<std::string> Labels(const ExperimentFigure& figure) {
  std::vector<std::string> labels;
  for (const auto& series : figure.series) labels.push_back(series.label);
  return labels;
}

// A small Car on the Hill experiment: one run of 5 expert episodes at eps 0,
// 2 FQI iterations on 60 random episodes with 3 trees, a 101^2 DP expert.
CarExperimentOptions SmallCar() {
  return {.runs = 1,
          .expert_episodes = 5,
          .eps = {0.0},
          .fqi_iterations = 2,
          .random_episodes = 60,
          .num_trees = 3,
          .expert_grid = 101};
}

TEST(TaxiExperiment, CurvesOfEveryMethodShareTheAxisAndCrIrlLearns) {
  const TaxiExperimentOptions o = SmallTaxi(/*runs=*/2, /*iterations=*/40, /*expert_episodes=*/50);
  auto r = RunTaxiExperiment(o);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->figures.size(), 2u);  // Fig. 5.3 and 5.4 for eps = 0.1
  const ExperimentFigure* f = Figure(*r, "fig5_3_eps0.1");
  ASSERT_NE(f, nullptr);
  // Six methods; a baseline whose solver fails is left out with a note.
  ASSERT_GE(f->series.size(), 4u);
  for (const std::string& n : r->notes) std::cout << "note: " << n << "\n";
  EXPECT_EQ(f->series[0].label, "true reward");
  EXPECT_EQ(f->series[1].label, "CR-IRL");
  EXPECT_EQ(f->series[3].label, "BC");
  if (f->series.size() > 4) EXPECT_EQ(f->series[4].label, "ME-IRL");
  for (const Series& s : f->series) {
    EXPECT_EQ(s.x, (std::vector<double>{0, 10, 20, 30, 40})) << s.label;
    EXPECT_EQ(s.mean.size(), 5u);
  }
  // BC is a policy: a flat line.
  EXPECT_EQ(f->series[3].mean.front(), f->series[3].mean.back());
  const double uniform = Check(*r, "fig5_3_eps0.1.uniform_return");
  const double cr = Check(*r, "fig5_3_eps0.1.CR-IRL.final_return");
  const double tr = Check(*r, "fig5_3_eps0.1.true reward.final_return");
  std::cout << "uniform " << uniform << " CR-IRL final " << cr << " true final " << tr
            << " BC " << Check(*r, "fig5_3_eps0.1.BC.final_return") << "\n";
  EXPECT_NEAR(f->series[1].mean.front(), uniform, 1e-9 * std::abs(uniform));
  EXPECT_GT(cr, uniform);
  ASSERT_EQ(r->tables.size(), 2u);  // taxi_speed and taxi_checkpoints (n = 30 <= 40)
  EXPECT_EQ(r->tables[0].rows.size(), f->series.size());
  EXPECT_EQ(r->tables[1].rows.size(), f->series.size());
}

// Data sets x learner runs: each data-dependent method's curves aggregate
// datasets x runs runs; the checkpoint table reports the return at the
// requested iterations; methods run in the order given.
TEST(TaxiExperiment, DatasetsMultiplyTheRunsAndCheckpointsAreReported) {
  TaxiExperimentOptions o = SmallTaxi(/*runs=*/1, /*iterations=*/20, /*expert_episodes=*/30);
  o.datasets = 2;
  o.methods = {Method::kTrueReward, Method::kBc, Method::kCrIrl};
  o.checkpoints = {10, 20, 300};
  auto r = RunTaxiExperiment(o);
  ASSERT_TRUE(r.ok()) << r.status();
  const ExperimentFigure* f = Figure(*r, "fig5_3_eps0.1");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(f->series.size(), 3u);
  EXPECT_EQ(f->series[1].label, "BC");
  EXPECT_EQ(f->series[2].label, "CR-IRL");
  ASSERT_EQ(r->tables.size(), 2u);
  const ExperimentTable& t = r->tables[1];
  EXPECT_EQ(t.id, "taxi_checkpoints");
  // eps, ECO-R, method, n = 10, n = 20 (300 > iterations is skipped), runs.
  EXPECT_EQ(t.header.size(), 6u);
  ASSERT_EQ(t.rows.size(), 3u);
  for (const auto& row : t.rows) EXPECT_EQ(row.back(), "2") << row[2];
  EXPECT_NEAR(Check(*r, "fig5_3_eps0.1.CR-IRL.return_at20"),
              Check(*r, "fig5_3_eps0.1.CR-IRL.final_return"), 1e-12);
  // BC's two policies (one per data set) differ, so its interval is open.
  EXPECT_LT(f->series[1].lower.back(), f->series[1].upper.back());
}

// An in-memory RunCache (the CLI's keeps files; run_cache.h).
class MemoryRunCache : public RunCache {
 public:
  std::optional<EvaluationResult> Load(const std::string& key) override {
    ++loads;
    for (const auto& [k, r] : entries) {
      if (k == key) {
        ++hits;
        return r;
      }
    }
    return std::nullopt;
  }
  absl::Status Store(const std::string& key, const EvaluationResult& r) override {
    entries.emplace_back(key, r);
    return absl::OkStatus();
  }
  std::vector<std::pair<std::string, EvaluationResult>> entries;
  int loads = 0, hits = 0;
};

// Resuming from the cache gives the same report as computing; each unit
// (method x data set; the data-independent true reward once) is stored
// once under its own key, and a changed setting misses the cache.
TEST(TaxiExperiment, ARunCacheResumesToTheSameReport) {
  TaxiExperimentOptions o = SmallTaxi(/*runs=*/1, /*iterations=*/10, /*expert_episodes=*/30);
  o.datasets = 2;
  o.eval_every = 5;
  o.methods = {Method::kTrueReward, Method::kCrIrl};
  MemoryRunCache cache;
  o.cache = &cache;
  auto first = RunTaxiExperiment(o);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(cache.hits, 0);
  ASSERT_EQ(cache.entries.size(), 3u);  // true reward once, CR-IRL per data set
  EXPECT_NE(cache.entries[1].first, cache.entries[2].first);
  auto resumed = RunTaxiExperiment(o);
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  EXPECT_EQ(cache.hits, 3);
  EXPECT_EQ(cache.entries.size(), 3u);
  ASSERT_EQ(first->checks.size(), resumed->checks.size());
  for (size_t i = 0; i < first->checks.size(); ++i) {
    EXPECT_EQ(first->checks[i], resumed->checks[i]);
  }
  o.iterations = 15;
  ASSERT_TRUE(RunTaxiExperiment(o).ok());
  EXPECT_EQ(cache.hits, 3);  // nothing reused at other settings
  EXPECT_EQ(cache.entries.size(), 6u);
}

TEST(TaxiExperiment, MethodListsAreValidated) {
  TaxiExperimentOptions o;
  o.methods = {Method::kTrueReward, Method::kGirlSquare};
  EXPECT_THAT(RunTaxiExperiment(o).status().message(), HasSubstr("GIRL-square"));
  o.methods = {Method::kTrueReward, Method::kBc, Method::kBc};
  EXPECT_THAT(RunTaxiExperiment(o).status().message(), HasSubstr("twice"));
  o.methods = {Method::kCrIrl};
  EXPECT_THAT(RunTaxiExperiment(o).status().message(), HasSubstr("true reward"));
  o = TaxiExperimentOptions{};
  o.datasets = 0;
  EXPECT_THAT(RunTaxiExperiment(o).status().message(), HasSubstr("datasets"));
  for (Method m : TaxiMethods()) EXPECT_EQ(*ParseMethod(MethodName(m)), m);
  for (Method m : LqgMethods()) EXPECT_EQ(*ParseMethod(MethodName(m)), m);
  EXPECT_EQ(ParseMethod("GAIL").status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(TaxiExperiment, OptionsAreValidatedByName) {
  TaxiExperimentOptions o;
  o.eps = {1.5};
  EXPECT_THAT(RunTaxiExperiment(o).status().message(), HasSubstr("eps"));
  o = TaxiExperimentOptions{};
  o.trajectory_counts = {0};
  EXPECT_THAT(RunTaxiExperiment(o).status().message(), HasSubstr("trajectory_counts"));
  LqgExperimentOptions l;
  l.sigma2 = {};
  EXPECT_THAT(RunLqgExperiment(l).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  CarExperimentOptions c;
  c.expert_grid = 1;
  EXPECT_THAT(RunCarExperiment(c).status().message(), HasSubstr("expert_grid"));
  c = CarExperimentOptions{};
  c.rbf_width = 0.0;
  EXPECT_THAT(RunCarExperiment(c).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(RunCarExperiment(c).status().message(), HasSubstr("rbf_width"));
  c = CarExperimentOptions{};
  c.rbf_centres_per_dim = 0;
  EXPECT_THAT(RunCarExperiment(c).status().message(), HasSubstr("rbf_centres_per_dim"));
}

TEST(LqgExperiment, TablesAndCurvesOnOneVariance) {
  const LqgExperimentOptions o{.runs = 2,
                               .iterations = 20,
                               .record_every = 10,
                               .sigma2 = {1.0},
                               .table_repeats = 2,
                               .trajectory_counts = {5},
                               .neighbours = {1},
                               .sensitivity_runs = 2};
  auto r = RunLqgExperiment(o);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->tables.size(), 3u);
  EXPECT_EQ(r->tables[0].id, "table5_2");
  EXPECT_EQ(r->tables[0].rows.size(), 5u);
  // No thesis column for a variance the thesis did not use.
  EXPECT_EQ(r->tables[0].header.size(), 2u);
  const double h_cr = Check(*r, "table5_3.CR-IRL.sigma1");
  const double h_true = Check(*r, "table5_3.true reward.sigma1");
  std::cout << "Hessian CR-IRL " << h_cr << " true " << h_true << " gradient GIRL-square "
            << Check(*r, "table5_2.GIRL-square.sigma1") << "\n";
  // Table 5.3: CR-IRL's Hessian is negative (the expert's parameter is a
  // maximum). Measured (2 datasets, seed 1): CR-IRL -939, true -1046 on the
  // [0, 1] scale, so we do not assert the thesis's ordering here (see
  // docs/results.md).
  EXPECT_LT(h_cr, 0.0);
  EXPECT_LT(h_true, 0.0);
  const ExperimentFigure* f = Figure(*r, "fig5_11_sigma2_1");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(f->series.size(), 6u);  // k* and five rewards
  for (size_t i = 1; i < f->series.size(); ++i) {
    EXPECT_NEAR(f->series[i].mean.front(), -0.2, 1e-12) << f->series[i].label;
  }
  ASSERT_NE(Figure(*r, "fig5_14_sigma2_1"), nullptr);
  EXPECT_EQ(Figure(*r, "fig5_14_sigma2_1")->series.size(), 2u);  // 1NN with / without penalty
}

// The V-estimate study on one data set: the paired table and the return
// landscapes. The true reward's Monte Carlo landscape must peak at the grid
// point nearest k* = -0.615 (-0.6) and rise from k0 towards it; a CR-IRL
// reward gets one landscape row per estimator.
TEST(LqgValueStudy, TablesAndTheTrueRewardsLandscapePeakAtKStar) {
  LqgValueStudyOptions o{
      .datasets = 1, .sigma2 = {1.0}, .checkpoints = {5}, .landscape_episodes = 40};
  auto r = RunLqgValueStudy(o);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->tables.size(), 3u);
  EXPECT_EQ(r->tables[0].id, "lqg_value_study");
  EXPECT_EQ(r->tables[0].rows.size(), 5u);  // true reward + 4 estimators
  EXPECT_EQ(r->tables[1].id, "lqg_value_landscape_summary");
  EXPECT_EQ(r->tables[2].id, "lqg_value_landscape");
  ASSERT_EQ(r->tables[2].rows.size(), 5u);
  EXPECT_EQ(r->tables[2].rows[0][2], "true reward");
  EXPECT_EQ(r->tables[2].rows[0][3], "-0.6");
  EXPECT_EQ(Check(*r, "lqg_value.true reward.sigma1.argmax_near_kstar"), 1.0);
  EXPECT_EQ(Check(*r, "lqg_value.true reward.sigma1.slope_towards"), 1.0);
  const double cr = Check(*r, "lqg_value.kernel, median h.sigma1.argmax_near_kstar");
  EXPECT_TRUE(cr == 0.0 || cr == 1.0);

  o.landscape_episodes = 0;  // skipped: the paired table only
  r = RunLqgValueStudy(o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->tables.size(), 1u);
  o.landscape_episodes = -1;
  EXPECT_THAT(RunLqgValueStudy(o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("landscape_episodes")));
}

// The generalisation study (issue 23): one row per method next to the true
// reward, with the within-true + 0.05 fraction and the diagnostic's verdict.
TEST(LqgValueStudy, GeneralizationStudyTableHasARowPerMethodAndTheVerdicts) {
  LqgValueStudyOptions o{.datasets = 2,
                         .sigma2 = {0.01},
                         .checkpoints = {5},
                         .landscape_episodes = 0,
                         .generalize = {Generalization::kNone,
                                        Generalization::kRewardBasisScaled}};
  auto r = RunLqgValueStudy(o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->name, "lqg-generalize");
  ASSERT_EQ(r->tables.size(), 2u);
  const ExperimentTable& t = r->tables[0];
  EXPECT_EQ(t.id, "lqg_generalize");
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.rows[0][1], "true reward");
  EXPECT_EQ(t.rows[1][1], "none");
  EXPECT_EQ(t.rows[2][1], "reward-basis-scaled");
  EXPECT_EQ(t.rows[0][2], "1.00");  // the true reward is within itself + 0.05
  // "k / 2" verdict counts for the CR-IRL rows.
  EXPECT_THAT(t.rows[2][4], ::testing::EndsWith(" / 2"));
  EXPECT_EQ(Check(*r, "lqg_generalize.true reward.sigma0.01.frac_within_at5"), 1.0);
  const double right = Check(*r, "lqg_generalize.reward-basis-scaled.sigma0.01.verdict_right");
  EXPECT_GE(right, 0.0);
  EXPECT_LE(right, 1.0);
  o.holdout_folds = 1;
  EXPECT_THAT(RunLqgValueStudy(o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("holdout_folds")));
}

TEST(CarExperiment, ExpertReturnAndTrajectoriesOnTinyFqi) {
  CarExperimentOptions o = SmallCar();
  o.fqi_iterations = 3;
  o.random_episodes = 100;
  o.num_trees = 5;
  auto r = RunCarExperiment(o);
  ASSERT_TRUE(r.ok()) << r.status();
  // car_on_hill.h: the DP expert reaches the top in 19 steps from s0.
  EXPECT_NEAR(Check(*r, "fig5_20_eps0.expert_return"), std::pow(0.95, 18), 1e-12);
  ASSERT_EQ(r->figures.size(), 2u);
  const ExperimentFigure* t = Figure(*r, "fig5_21_eps0");
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->series.size(), 5u);  // 3 expert episodes, BC, CR-IRL + FQI
  EXPECT_NEAR(t->series[0].x.front(), -0.5, 1e-12);  // every trajectory starts at s0
  EXPECT_EQ(r->tables[0].rows.size(), 4u);
  // The thesis's RBF policy (eq. 5.8): 1600 parameters, of which the wide
  // (delta = 0.01) features leave a small numerical rank.
  const double rank = Check(*r, "fig5_20_eps0.policy_rank");
  EXPECT_GT(rank, 1.0);
  EXPECT_LT(rank, 100.0);
  std::cout << "policy rank " << rank << "; CR-IRL final "
            << Check(*r, "fig5_20_eps0.CR-IRL.final_return") << " BC "
            << Check(*r, "fig5_20_eps0.BC.final_return") << "\n";
}

// Issue 23: one CR-IRL curve per absorbing-state rule, labelled by rule, with
// the learning-speed checks; the rules' terminal rewards are in the notes.
TEST(CarExperiment, OneCurvePerAbsorbingRule) {
  CarExperimentOptions o = SmallCar();
  o.absorbing = {AbsorbingRule::kNone, AbsorbingRule::kAuthors, AbsorbingRule::kBest};
  auto r = RunCarExperiment(o);
  ASSERT_TRUE(r.ok()) << r.status();
  const ExperimentFigure* f = Figure(*r, "fig5_20_eps0");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(Labels(*f), (std::vector<std::string>{"true reward", "CR-IRL (none)",
                                                  "CR-IRL (authors)", "CR-IRL (best)", "BC",
                                                  "expert (DP)"}));
  EXPECT_EQ(r->tables[0].rows.size(), 6u);
  for (const char* name : {"true reward", "CR-IRL (none)", "CR-IRL (authors)", "CR-IRL (best)"}) {
    const double first = Check(*r, absl::StrCat("fig5_20_eps0.", name, ".first_090"));
    EXPECT_GE(first, 1.0);
    EXPECT_LE(first, 3.0);  // iterations + 1 = never
    const double at_end = Check(*r, absl::StrCat("fig5_20_eps0.", name, ".final_runs_090"));
    EXPECT_TRUE(at_end == 0.0 || at_end == 1.0);
  }
  // The expert's episodes all reach the top at eps 0: the best rule's
  // terminal rewards (margin 1) are in the notes.
  bool noted = false;
  for (const std::string& n : r->notes) {
    noted = noted || n.find("rule best: continuing offset -2") != std::string::npos;
  }
  EXPECT_TRUE(noted);
  o.absorbing.clear();
  EXPECT_THAT(RunCarExperiment(o).status().message(), HasSubstr("absorbing: empty"));
  o.absorbing = {AbsorbingRule::kBest};
  o.absorbing_margin = -1.0;
  EXPECT_THAT(RunCarExperiment(o).status().message(), HasSubstr("absorbing.margin"));
}

// One CR-IRL solve per generalize method: labelled by method (and rule when
// both vary), each solve's extension bandwidths in the notes.
TEST(CarExperiment, OneSolvePerGeneralizeMethod) {
  CarExperimentOptions o = SmallCar();
  o.generalize = {Generalization::kNone, Generalization::kScaledExtension};
  auto r = RunCarExperiment(o);
  ASSERT_TRUE(r.ok()) << r.status();
  const ExperimentFigure* f = Figure(*r, "fig5_20_eps0");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(Labels(*f), (std::vector<std::string>{"true reward", "CR-IRL (none)",
                                                  "CR-IRL (scaled-knn)", "BC", "expert (DP)"}));
  EXPECT_GE(Check(*r, "fig5_20_eps0.CR-IRL (scaled-knn).first_090"), 1.0);
  // The thesis's bandwidths for none; scaled-knn takes sigma_A = sigma_p =
  // the RBF policy's sigma (sqrt 0.01) from the data.
  int found = 0;
  for (const std::string& n : r->notes) {
    if (n.find("generalize none:") != std::string::npos) {
      EXPECT_THAT(n, HasSubstr("sigma_S 4, sigma_A 4, sigma_p 4"));
      ++found;
    }
    if (n.find("generalize scaled-knn:") != std::string::npos) {
      EXPECT_THAT(n, HasSubstr("sigma_A 0.1, sigma_p 0.1"));
      ++found;
    }
  }
  EXPECT_EQ(found, 2);
  o.absorbing = {AbsorbingRule::kNone, AbsorbingRule::kBest};
  o.generalize = {Generalization::kNone, Generalization::kScaledExtension};
  r = RunCarExperiment(o);
  ASSERT_TRUE(r.ok()) << r.status();
  f = Figure(*r, "fig5_20_eps0");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(Labels(*f),
            (std::vector<std::string>{"true reward", "CR-IRL (none, none)", "CR-IRL (none, best)",
                                      "CR-IRL (scaled-knn, none)", "CR-IRL (scaled-knn, best)",
                                      "BC", "expert (DP)"}));
  o.generalize.clear();
  EXPECT_THAT(RunCarExperiment(o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("generalize: empty")));
}

// true_reward = false leaves out the true reward's curve, row and checks.
TEST(CarExperiment, WithoutTheTrueRewardCurve) {
  CarExperimentOptions o = SmallCar();
  o.true_reward = false;
  auto r = RunCarExperiment(o);
  ASSERT_TRUE(r.ok()) << r.status();
  const ExperimentFigure* f = Figure(*r, "fig5_20_eps0");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(Labels(*f), (std::vector<std::string>{"CR-IRL", "BC", "expert (DP)"}));
  EXPECT_EQ(r->tables[0].rows.size(), 3u);
  for (const auto& [name, value] : r->checks) {
    EXPECT_EQ(name.find("true reward"), std::string::npos) << name;
  }
  EXPECT_GE(Check(*r, "fig5_20_eps0.CR-IRL.first_090"), 1.0);
  EXPECT_EQ(r->seeds.size(), 1u);
}

// docs/results.md, "Car on the Hill with the scaled extension": what makes
// the default reward teach FQI from its first iteration is that it prefers
// the expert's action at every state of the expert's path from s0 (a
// one-step shaping reward); the thesis's extension (bandwidths 4) prefers
// the other action on most of them. Measured on fresh data (seed 2000,
// eps 0.1): 19 / 19 against 2 / 19 on the 301^2 expert.
TEST(CarExperiment, ScaledExtensionPrefersTheExpertsActionAlongItsPath) {
  CarExperimentOptions o;
  const car_on_hill::CarOnHillSpec spec;
  auto expert = car_on_hill::DpExpert::Solve(
      spec, {.num_positions = 101, .num_velocities = 101});
  ASSERT_TRUE(expert.ok()) << expert.status();
  auto data = car_on_hill::SampleEpisodes(*expert, 0.1, {.num_episodes = 20, .seed = 2000});
  ASSERT_TRUE(data.ok()) << data.status();
  int agree[2] = {0, 0};
  int steps = 0;
  for (int m = 0; m < 2; ++m) {
    o.generalize = {m == 0 ? Generalization::kScaledExtension : Generalization::kNone};
    ContinuousCrIrlOptions co = CarSolveOptions(o);
    co.holdout.folds = 0;
    auto cr = SolveContinuous(*data, co);
    ASSERT_TRUE(cr.ok()) << cr.status();
    car_on_hill::State s = spec.initial_state;
    steps = 0;
    for (int t = 0; t < spec.horizon; ++t) {
      const double a = expert->Action(s);
      Matrix states(2, 2);
      states << s.position, s.velocity, s.position, s.velocity;
      const Matrix actions = (Matrix(2, 1) << a, -a).finished();
      auto r = cr->model->Evaluate(states, actions);
      ASSERT_TRUE(r.ok()) << r.status();
      agree[m] += (*r)(0) > (*r)(1) ? 1 : 0;
      ++steps;
      const car_on_hill::Transition tr = car_on_hill::Step(spec, s, a);
      s = tr.next;
      if (tr.terminal) break;
    }
  }
  EXPECT_EQ(steps, 19);
  EXPECT_EQ(agree[0], steps);
  EXPECT_LT(agree[1], steps / 2);
  std::cout << "expert's action preferred on " << agree[0] << " (scaled-knn) and " << agree[1]
            << " (none) of " << steps << " steps\n";
}

}  // namespace
}  // namespace crirl::eval
