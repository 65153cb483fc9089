// SolveContinuous with the episode bootstrap (core/continuous/
// continuous_bootstrap.cc) and the interval-valued kNN extension.
#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <vector>

#include "core/continuous/continuous_crirl.h"
#include "core/envs/lqg.h"
#include "absl/strings/match.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/expert_data.h"
#include "tests/support/status_matchers.h"
#include "tests/support/two_thread_executor.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;

// The 1D LQG expert's episodes.
const ContinuousDataset& Lqg(int32_t episodes) {
  return testutil::CachedLqgExpert(1, 1.0, episodes, /*seed=*/17);
}

ContinuousCrIrlOptions Options(int32_t replicates, uint64_t seed) {
  ContinuousCrIrlOptions o;
  o.covariance = Matrix::Constant(1, 1, 1.0);
  o.bootstrap.replicates = replicates;
  o.bootstrap.seed = seed;
  return o;
}

TEST(ContinuousBootstrap, SameSeedSameIntervalsOnAnyThreadCount) {
  const ContinuousDataset& data = Lqg(10);
  ContinuousCrIrlOptions o = Options(6, 5);
  auto a = SolveContinuous(data, o);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(a->bootstrap.has_value());
  o.bootstrap.executor = testutil::RunOnTwoThreads;
  auto b = SolveContinuous(data, o);
  ASSERT_TRUE(b.ok()) << b.status();
  ASSERT_EQ(a->bootstrap->lower.size(), data.NumSteps());
  for (Eigen::Index i = 0; i < a->bootstrap->lower.size(); ++i) {
    ASSERT_EQ(std::bit_cast<uint64_t>(a->bootstrap->lower(i)),
              std::bit_cast<uint64_t>(b->bootstrap->lower(i)));
    ASSERT_EQ(std::bit_cast<uint64_t>(a->bootstrap->upper(i)),
              std::bit_cast<uint64_t>(b->bootstrap->upper(i)));
  }
  // The full-data result is the plain solve's.
  auto plain = SolveContinuous(data, Options(0, 5));
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_FALSE(plain->bootstrap.has_value());
  EXPECT_EQ((plain->reward - a->reward).cwiseAbs().maxCoeff(), 0.0);
}

TEST(ContinuousBootstrap, IntervalsCoverTheFullRewardAndShrinkWithMoreEpisodes) {
  auto small = SolveContinuous(Lqg(10), Options(10, 2));
  ASSERT_TRUE(small.ok()) << small.status();
  auto large = SolveContinuous(Lqg(40), Options(10, 2));
  ASSERT_TRUE(large.ok()) << large.status();
  auto summarize = [](const ContinuousCrIrlResult& r, double* inside) {
    const BootstrapIntervals& b = *r.bootstrap;
    const double rms = r.reward.norm() / std::sqrt(static_cast<double>(r.reward.size()));
    std::vector<double> widths;
    int64_t in = 0;
    for (Eigen::Index i = 0; i < r.reward.size(); ++i) {
      if (std::isnan(b.lower(i))) continue;
      EXPECT_LE(b.lower(i), b.upper(i));
      widths.push_back((b.upper(i) - b.lower(i)) / rms);
      if (b.lower(i) <= r.reward(i) && r.reward(i) <= b.upper(i)) ++in;
    }
    *inside = static_cast<double>(in) / static_cast<double>(widths.size());
    return Quantile(widths, 0.5);
  };
  double inside_small = 0.0, inside_large = 0.0;
  const double w_small = summarize(*small, &inside_small);
  const double w_large = summarize(*large, &inside_large);
  std::cout << "1D LQG, 10 replicates: median relative width 10 episodes " << w_small
            << " (full reward inside " << inside_small << "), 40 episodes " << w_large
            << " (inside " << inside_large << ")\n";
  EXPECT_GE(inside_small, 0.8);
  EXPECT_GE(inside_large, 0.8);
  EXPECT_LT(w_large, 0.8 * w_small);
}

// Each replicate is the solve of its resampled episodes from scratch (the
// same options; the held-out diagnostic, which does not change the reward,
// and the kNN extension, which the intervals do not use, are skipped): the
// intervals of 2 replicates are, bit for bit, the quantiles of those two
// solves' rewards mapped onto the full-data samples and rescaled.
TEST(ContinuousBootstrap, EachReplicateIsTheFromScratchSolveOfItsResample) {
  const ContinuousDataset& data = Lqg(10);
  const ContinuousCrIrlOptions o = Options(2, 9);
  ASSERT_GE(o.holdout.folds, 2);
  auto boot = SolveContinuous(data, o);
  ASSERT_TRUE(boot.ok()) << boot.status();
  ASSERT_TRUE(boot->bootstrap.has_value());
  const Eigen::Index n = data.NumSteps();
  std::vector<int64_t> offset(data.episodes.size() + 1, 0);
  for (size_t e = 0; e < data.episodes.size(); ++e) {
    offset[e + 1] = offset[e] + data.episodes[e].num_steps();
  }
  std::vector<std::vector<double>> per_point(static_cast<size_t>(n));
  for (int32_t b = 0; b < 2; ++b) {
    const std::vector<int32_t> episodes =
        ResampleEpisodes(9, b, static_cast<int32_t>(data.episodes.size()));
    ContinuousDataset resample = data;
    resample.episodes.clear();
    for (int32_t e : episodes) resample.episodes.push_back(data.episodes[e]);
    auto scratch = SolveContinuous(resample, Options(0, 0));
    ASSERT_TRUE(scratch.ok()) << scratch.status();
    // The reward-only solve a replicate runs gives the same reward, no model.
    auto reward_only = SolveContinuousWithoutBootstrap(resample, Options(0, 0), {},
                                                       ContinuousSolveOutput::kRewardOnly);
    ASSERT_TRUE(reward_only.ok()) << reward_only.status();
    EXPECT_FALSE(reward_only->model.has_value());
    EXPECT_FALSE(reward_only->summary.holdout.has_value());
    ASSERT_EQ(reward_only->reward.size(), scratch->reward.size());
    EXPECT_EQ((reward_only->reward - scratch->reward).cwiseAbs().maxCoeff(), 0.0);
    // Mapped onto the full data: the mean of a sample's copies.
    Vector sum = Vector::Zero(n), copies = Vector::Zero(n);
    Eigen::Index j = 0;
    for (int32_t e : episodes) {
      for (int64_t i = offset[e]; i < offset[e + 1]; ++i, ++j) {
        sum(i) += scratch->reward(j);
        copies(i) += 1.0;
      }
    }
    double full_sq = 0.0, rep_sq = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (copies(i) == 0.0) continue;
      const double v = sum(i) / copies(i);
      full_sq += boot->reward(i) * boot->reward(i);
      rep_sq += v * v;
    }
    const double scale = std::sqrt(full_sq / rep_sq);
    for (Eigen::Index i = 0; i < n; ++i) {
      if (copies(i) > 0.0) per_point[static_cast<size_t>(i)].push_back(scale * (sum(i) / copies(i)));
    }
  }
  int64_t both = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::vector<double>& values = per_point[static_cast<size_t>(i)];
    if (values.empty()) {
      EXPECT_TRUE(std::isnan(boot->bootstrap->lower(i))) << "sample " << i;
      continue;
    }
    if (values.size() == 2) ++both;
    // The quantile levels as RunBootstrap writes them ((1 -+ level) / 2).
    ASSERT_EQ(boot->bootstrap->lower(i), Quantile(values, (1.0 - o.bootstrap.level) / 2.0))
        << "sample " << i;
    ASSERT_EQ(boot->bootstrap->upper(i), Quantile(values, (1.0 + o.bootstrap.level) / 2.0))
        << "sample " << i;
  }
  EXPECT_GT(both, 0);
}

// The held-out diagnostic's fold solves (on by default) are plain solves: a
// job's bootstrap runs its replicates once, not once more per fold (it did:
// 2 folds x 4 replicates extra, seen as repeated "bootstrap" phases in the
// web view's timeline).
TEST(ContinuousBootstrap, TheHeldOutFoldsDoNotBootstrapAgain) {
  const ContinuousDataset& data = Lqg(10);
  ContinuousCrIrlOptions o = Options(4, 3);
  ASSERT_GE(o.holdout.folds, 2);
  int32_t replicate_reports = 0;
  const ProgressCallback count = [&](const Progress& p) {
    if (p.phase == "bootstrap" && absl::StrContains(p.message, "replicate 1/")) ++replicate_reports;
    return true;
  };
  // Every replicate reports "replicate 1/4: <phase>" until the first one
  // ends: count the starts of bootstraps by the first report of each run.
  int32_t bootstraps = 0;
  bool in_bootstrap = false;
  const ProgressCallback runs = [&](const Progress& p) {
    count(p);
    const bool now = p.phase == "bootstrap";
    if (now && !in_bootstrap) ++bootstraps;
    in_bootstrap = now;
    return true;
  };
  auto r = SolveContinuous(data, o, runs);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_TRUE(r->bootstrap.has_value());
  EXPECT_EQ(bootstraps, 1) << "bootstrap phases: one for the job, none inside the held-out folds";
  EXPECT_GT(replicate_reports, 0);
}

TEST(ContinuousBootstrap, RbfReplicatesKeepTheFullDataGrid) {
  ContinuousCrIrlOptions o = Options(4, 1);
  o.policy = ContinuousPolicyModel::kGaussianRbf;
  o.rbf.centres_per_dim = 4;
  auto r = SolveContinuous(Lqg(10), o);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_TRUE(r->bootstrap.has_value());
  EXPECT_EQ(r->bootstrap->failed_replicates, 0);
  EXPECT_GT(r->bootstrap->visited.mean(), 0.5);  // about 1 - 1/e of the episodes per replicate
}

TEST(ContinuousBootstrap, CancelInsideTheReplicates) {
  int32_t polls = 0;
  auto r = SolveContinuous(Lqg(10), Options(20, 1), [&](const Progress& p) {
    if (p.phase != "bootstrap") return true;
    return ++polls < 3;
  });
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kCancelled, HasSubstr("bootstrap")));
}

TEST(ContinuousBootstrap, BadLevelIsInvalidNamingTheField) {
  ContinuousCrIrlOptions o = Options(4, 1);
  o.bootstrap.level = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(SolveContinuous(Lqg(10), o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bootstrap.level")));
}

// Support values r, intervals [r - 1, r + 2]: the extension is a convex
// combination of support values, so its interval is [R - 1, R + 2] exactly.
TEST(EvaluateRewardInterval, ShiftsWithTheSupportEndsAndBoundsThePenalisedForm) {
  Matrix states(5, 1), actions(5, 1);
  states << 0.0, 1.0, 2.0, 3.0, 4.0;
  actions << 0.0, 0.5, -0.5, 1.0, 0.0;
  const Vector values = (Vector(5) << 0.3, -0.2, 0.5, 0.1, -0.4).finished();
  auto model = KnnRewardModel::Create(states, actions, values);
  ASSERT_TRUE(model.ok()) << model.status();
  BootstrapIntervals b;
  b.lower = values.array() - 1.0;
  b.upper = values.array() + 2.0;
  b.upper(3) = std::numeric_limits<double>::quiet_NaN();  // never visited: its own value
  b.lower(3) = std::numeric_limits<double>::quiet_NaN();
  Matrix qs(3, 1), qa(3, 1);
  qs << 0.4, 2.5, 3.0;
  qa << 0.1, 0.0, 1.0;
  auto point = model->Evaluate(qs, qa);
  ASSERT_TRUE(point.ok());
  auto interval = EvaluateRewardInterval(*model, b, qs, qa);
  ASSERT_TRUE(interval.ok()) << interval.status();
  EXPECT_NEAR(interval->lower(0), (*point)(0) - 1.0, 1e-12);
  EXPECT_NEAR(interval->upper(0), (*point)(0) + 2.0, 1e-12);
  for (int j = 0; j < 3; ++j) {
    EXPECT_LE(interval->lower(j), (*point)(j));
    EXPECT_GE(interval->upper(j), (*point)(j));
  }
  // The penalised form normalises both ends by the model's own range.
  KnnRewardOptions penalised;
  penalised.penalty.enabled = true;
  auto pm = KnnRewardModel::Create(states, actions, values, penalised);
  ASSERT_TRUE(pm.ok());
  auto pp = pm->Evaluate(qs, qa);
  auto pi = EvaluateRewardInterval(*pm, b, qs, qa);
  ASSERT_TRUE(pi.ok()) << pi.status();
  for (int j = 0; j < 3; ++j) {
    EXPECT_LE(pi->lower(j), (*pp)(j));
    EXPECT_GE(pi->upper(j), (*pp)(j));
  }
  BootstrapIntervals wrong;
  wrong.lower = Vector::Zero(2);
  wrong.upper = Vector::Zero(2);
  EXPECT_THAT(EvaluateRewardInterval(*model, wrong, qs, qa).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bootstrap")));
}

}  // namespace
}  // namespace crirl
