// Episode bootstrap (core/steps/bootstrap.h) and the finite driver's use of
// it (SolveFinite with options.bootstrap): option checks, the seeded
// resampling, quantiles, reproducibility whatever the executor, coverage of
// the full-data reward on Taxi, intervals narrowing with more episodes,
// cancellation inside the replicates.
#include "core/steps/bootstrap.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/crirl.h"
#include "core/envs/taxi.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/expert_data.h"
#include "tests/support/status_matchers.h"
#include "tests/support/two_thread_executor.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;

TEST(BootstrapOptions, BadLevelOrReplicatesNameTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (double level : {0.0, 1.0, -0.5, 1.5, nan}) {
    BootstrapOptions o;
    o.replicates = 10;
    o.level = level;
    EXPECT_THAT(o.Validate(),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bootstrap.level")))
        << level;
  }
  for (int32_t replicates : {-1, 1}) {
    BootstrapOptions o;
    o.replicates = replicates;
    EXPECT_THAT(o.Validate(),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bootstrap.replicates")))
        << replicates;
  }
  BootstrapOptions ok;
  EXPECT_TRUE(ok.Validate().ok());
  ok.replicates = 2;
  ok.level = 0.5;
  EXPECT_TRUE(ok.Validate().ok());
  CrIrlOptions finite;
  finite.bootstrap.level = 1.0;
  finite.bootstrap.replicates = 5;
  EXPECT_THAT(finite.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bootstrap.level")));
}

TEST(ResampleEpisodes, DependsOnSeedAndReplicateOnly) {
  const std::vector<int32_t> a = ResampleEpisodes(7, 3, 50);
  EXPECT_EQ(a, ResampleEpisodes(7, 3, 50));
  EXPECT_NE(a, ResampleEpisodes(7, 4, 50));
  EXPECT_NE(a, ResampleEpisodes(8, 3, 50));
  ASSERT_EQ(a.size(), 50u);
  for (int32_t e : a) {
    EXPECT_GE(e, 0);
    EXPECT_LT(e, 50);
  }
  // With replacement: some episodes repeat, some are left out (a repeat-free
  // draw of 50 from 50 has probability 50!/50^50 ~ 3e-21).
  std::vector<int32_t> sorted = a;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_NE(std::unique(sorted.begin(), sorted.end()), sorted.end());
  // Uniform: over many draws every episode's frequency is near 1/n.
  std::vector<int64_t> counts(10, 0);
  for (int32_t b = 0; b < 2000; ++b) {
    for (int32_t e : ResampleEpisodes(1, b, 10)) ++counts[e];
  }
  for (int64_t c : counts) EXPECT_NEAR(static_cast<double>(c) / 20000.0, 0.1, 0.01);
}

TEST(Quantile, InterpolatesBetweenOrderStatistics) {
  EXPECT_DOUBLE_EQ(Quantile({3.0, 1.0, 2.0, 4.0}, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Quantile({3.0, 1.0, 2.0, 4.0}, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(Quantile({3.0, 1.0, 2.0, 4.0}, 0.5), 2.5);
  // R: quantile(c(1, 2, 3, 4), 0.05) = 1.15.
  EXPECT_NEAR(Quantile({3.0, 1.0, 2.0, 4.0}, 0.05), 1.15, 1e-12);
  EXPECT_DOUBLE_EQ(Quantile({5.0}, 0.95), 5.0);
}

// A fake solve: point i's reward is the mean over the replicate's episodes
// of (episode + i), visited when i <= max episode; scaled by 2 on odd
// replicates (the normalisation must undo it).
ReplicateSolve FakeSolve(int32_t num_points) {
  return [num_points](int32_t b, const std::vector<int32_t>& episodes,
                      const ProgressCallback& progress) -> absl::StatusOr<Vector> {
    if (!ReportProgress(progress, {"fake", 0.5, ""}).ok()) {
      return absl::CancelledError("cancelled");
    }
    const int32_t max_episode = *std::max_element(episodes.begin(), episodes.end());
    Vector v = Vector::Constant(num_points, std::numeric_limits<double>::quiet_NaN());
    double mean = 0.0;
    for (int32_t e : episodes) mean += e;
    mean /= static_cast<double>(episodes.size());
    for (int32_t i = 0; i < num_points; ++i) {
      if (i <= max_episode) v(i) = (mean + i) * (b % 2 == 1 ? 2.0 : 1.0);
    }
    return v;
  };
}

TEST(RunBootstrap, SameIntervalsWhateverTheExecutorRunsFirst) {
  BootstrapOptions o;
  o.replicates = 16;
  o.seed = 11;
  const Vector full = Vector::LinSpaced(4, 1.0, 4.0);
  auto a = RunBootstrap(o, 6, full, FakeSolve(4), {}, 0.0, 1.0);
  ASSERT_TRUE(a.ok()) << a.status();
  o.executor = [](int32_t n, const std::function<void(int32_t)>& task) {
    std::vector<std::thread> threads;
    for (int32_t b = n - 1; b >= 0; b -= 2) {
      threads.emplace_back([&task, b] { task(b); });
    }
    for (int32_t b = n - 2; b >= 0; b -= 2) task(b);
    for (std::thread& t : threads) t.join();
  };
  auto c = RunBootstrap(o, 6, full, FakeSolve(4), {}, 0.0, 1.0);
  ASSERT_TRUE(c.ok()) << c.status();
  for (Eigen::Index i = 0; i < 4; ++i) {
    EXPECT_EQ(std::bit_cast<uint64_t>(a->lower(i)), std::bit_cast<uint64_t>(c->lower(i)));
    EXPECT_EQ(std::bit_cast<uint64_t>(a->upper(i)), std::bit_cast<uint64_t>(c->upper(i)));
    EXPECT_EQ(a->visited(i), c->visited(i));
    EXPECT_LE(a->lower(i), a->upper(i));
  }
  EXPECT_EQ(a->replicates, 16);
  EXPECT_EQ(a->failed_replicates, 0);
  EXPECT_DOUBLE_EQ(a->visited(0), 1.0);  // every replicate visits point 0
  EXPECT_DOUBLE_EQ(a->stable_sign_fraction, 1.0);  // all values positive
}

TEST(RunBootstrap, RescalesEachReplicateToTheFullNormOnItsPoints) {
  // Every replicate returns a multiple of the full reward: after the
  // normalisation each interval is the full value exactly.
  BootstrapOptions o;
  o.replicates = 5;
  const Vector full = (Vector(3) << 0.6, -0.8, 0.0).finished();
  auto solve = [&](int32_t b, const std::vector<int32_t>&,
                   const ProgressCallback&) -> absl::StatusOr<Vector> {
    return Vector(full * (b + 1.0) * 3.0);
  };
  auto r = RunBootstrap(o, 4, full, solve, {}, 0.0, 1.0);
  ASSERT_TRUE(r.ok()) << r.status();
  for (Eigen::Index i = 0; i < 3; ++i) {
    EXPECT_NEAR(r->lower(i), full(i), 1e-15);
    EXPECT_NEAR(r->upper(i), full(i), 1e-15);
  }
  EXPECT_NEAR(r->stable_sign_fraction, 2.0 / 3.0, 1e-15);  // 0 is not a stable sign
}

TEST(RunBootstrap, FailedReplicatesAreCountedAndHardErrorsStop) {
  BootstrapOptions o;
  o.replicates = 6;
  const Vector full = Vector::Ones(2);
  auto some_fail = [](int32_t b, const std::vector<int32_t>&,
                      const ProgressCallback&) -> absl::StatusOr<Vector> {
    if (b % 3 == 0) return absl::FailedPreconditionError("no selectable reward");
    return Vector(Vector::Ones(2));
  };
  auto r = RunBootstrap(o, 3, full, some_fail, {}, 0.0, 1.0);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->failed_replicates, 2);
  auto all_fail = [](int32_t, const std::vector<int32_t>&,
                     const ProgressCallback&) -> absl::StatusOr<Vector> {
    return absl::FailedPreconditionError("no selectable reward");
  };
  EXPECT_THAT(RunBootstrap(o, 3, full, all_fail, {}, 0.0, 1.0).status(),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("0 of 6")));
  auto hard = [](int32_t b, const std::vector<int32_t>&,
                 const ProgressCallback&) -> absl::StatusOr<Vector> {
    if (b == 2) return absl::InternalError("replicate two broke");
    return Vector(Vector::Ones(2));
  };
  EXPECT_THAT(RunBootstrap(o, 3, full, hard, {}, 0.0, 1.0).status(),
              StatusIs(absl::StatusCode::kInternal, HasSubstr("replicate two")));
}

TEST(RunBootstrap, ProgressIsPerReplicateAndMonotone) {
  BootstrapOptions o;
  o.replicates = 4;
  std::vector<double> fractions;
  std::vector<std::string> messages;
  auto r = RunBootstrap(o, 5, Vector::Ones(3), FakeSolve(3),
                        [&](const Progress& p) {
                          EXPECT_EQ(p.phase, "bootstrap");
                          fractions.push_back(p.fraction);
                          messages.push_back(p.message);
                          return true;
                        },
                        0.2, 1.0);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
  EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
  EXPECT_EQ(messages.back(), "replicate 4/4");
  EXPECT_GE(fractions.front(), 0.2);
}

// --- SolveFinite with a bootstrap, on Taxi (thesis 5.2) ---------------------

CrIrlOptions TaxiOptions(int32_t replicates, uint64_t seed) {
  CrIrlOptions options;
  options.eps = 0.1;
  options.completion.absorbing_state = taxi::kAbsorbingState;
  options.bootstrap.replicates = replicates;
  options.bootstrap.seed = seed;
  return options;
}

FiniteDataset Taxi(int32_t episodes, uint64_t seed) {
  auto data = testutil::SampleTaxiExpert(0.1, episodes, seed);
  EXPECT_TRUE(data.ok()) << data.status();
  data->data.num_states = taxi::kNumStates;
  data->data.num_actions = taxi::kNumActions;
  return data->data;
}

// The thesis's 40 Taxi features (5.2), shared by every solve below.
const Matrix& Features() {
  static const Matrix* features = new Matrix(taxi::Features());
  return *features;
}

TEST(FiniteBootstrap, SameSeedSameIntervalsOnAnyThreadCount) {
  const FiniteDataset data = Taxi(100, 5);
  CrIrlOptions options = TaxiOptions(8, 42);
  auto a = SolveFinite(data, &Features(), options);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(a->bootstrap.has_value());
  options.bootstrap.executor = testutil::RunOnTwoThreads;
  auto b = SolveFinite(data, &Features(), options);
  ASSERT_TRUE(b.ok()) << b.status();
  const BootstrapIntervals& x = *a->bootstrap;
  const BootstrapIntervals& y = *b->bootstrap;
  ASSERT_EQ(x.lower.size(), a->reward.size());
  for (Eigen::Index i = 0; i < x.lower.size(); ++i) {
    ASSERT_EQ(std::bit_cast<uint64_t>(x.lower(i)), std::bit_cast<uint64_t>(y.lower(i))) << i;
    ASSERT_EQ(std::bit_cast<uint64_t>(x.upper(i)), std::bit_cast<uint64_t>(y.upper(i))) << i;
  }
  // The full-data result itself is untouched by the bootstrap.
  CrIrlOptions plain = TaxiOptions(0, 42);
  auto p = SolveFinite(data, &Features(), plain);
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_FALSE(p->bootstrap.has_value());
  ASSERT_EQ(p->reward.size(), a->reward.size());
  EXPECT_EQ((p->reward - a->reward).cwiseAbs().maxCoeff(), 0.0);
  // Another seed, other replicates.
  options.bootstrap.seed = 43;
  auto c = SolveFinite(data, &Features(), options);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_GT((c->bootstrap->upper - x.upper).cwiseAbs().maxCoeff(), 0.0);
}

TEST(FiniteBootstrap, FullDataRewardLiesInsideItsIntervalsOnTaxi100) {
  const FiniteDataset data = Taxi(100, 9);
  auto r = SolveFinite(data, &Features(), TaxiOptions(40, 1));
  ASSERT_TRUE(r.ok()) << r.status();
  const BootstrapIntervals& b = *r->bootstrap;
  // Some pairs' rewards are zero in exact arithmetic (1e-13 here, against
  // entries of 0.2): there the reward and both bounds are round-off, and
  // whether one lies inside the others changes with the summation order of
  // any kernel. Containment is up to round-off of the largest entry.
  const double round_off = 1e-9 * r->reward.cwiseAbs().maxCoeff();
  int64_t inside = 0, counted = 0;
  for (Eigen::Index i = 0; i < r->reward.size(); ++i) {
    ASSERT_GE(b.visited(i), 0.0);
    ASSERT_LE(b.visited(i), 1.0);
    if (std::isnan(b.lower(i))) continue;
    ASSERT_LE(b.lower(i), b.upper(i));
    ++counted;
    if (b.lower(i) - round_off <= r->reward(i) && r->reward(i) <= b.upper(i) + round_off) ++inside;
  }
  ASSERT_GT(counted, r->reward.size() / 2);
  const double fraction = static_cast<double>(inside) / static_cast<double>(counted);
  std::cout << "Taxi-100, 40 replicates: full-data reward inside " << inside << " of " << counted
            << " intervals; stable sign " << b.stable_sign_fraction << "\n";
  EXPECT_GE(fraction, 0.9) << inside << " of " << counted;
  EXPECT_GT(b.stable_sign_fraction, 0.0);
  EXPECT_LE(b.stable_sign_fraction, 1.0);
}

// Median over the pairs both visit of the interval width, relative to the
// full-data reward's scale (both rewards have unit norm over their own D,
// and D grows with the episodes: compare per-pair widths in units of the
// pair's typical reward, the RMS over D).
double MedianRelativeWidth(const CrIrlResult& r) {
  const double rms = r.reward.norm() / std::sqrt(static_cast<double>(r.reward.size()));
  std::vector<double> widths;
  for (Eigen::Index i = 0; i < r.reward.size(); ++i) {
    if (!std::isnan(r.bootstrap->lower(i))) {
      widths.push_back((r.bootstrap->upper(i) - r.bootstrap->lower(i)) / rms);
    }
  }
  return Quantile(widths, 0.5);
}

TEST(FiniteBootstrap, IntervalsShrinkWithMoreEpisodes) {
  auto small = SolveFinite(Taxi(100, 21), &Features(), TaxiOptions(10, 3));
  ASSERT_TRUE(small.ok()) << small.status();
  auto large = SolveFinite(Taxi(1000, 21), &Features(), TaxiOptions(10, 3));
  ASSERT_TRUE(large.ok()) << large.status();
  const double w_small = MedianRelativeWidth(*small);
  const double w_large = MedianRelativeWidth(*large);
  std::cout << "median relative width: 100 episodes " << w_small << ", 1000 episodes " << w_large
            << "\n";
  EXPECT_LT(w_large, 0.7 * w_small) << "100 episodes: " << w_small << ", 1000: " << w_large;
}

// The replicates' fast path (warm-started BC, ECO-Q's range from a pivoted
// QR, no diagnostics or completion; core/crirl.cc) gives the reward a
// from-scratch SolveFinite of the same resampled episodes gives: with 2
// replicates the intervals are read off the two rescaled rewards (type 7
// quantiles of 2 values), and they match to 1e-5 of the reward's largest
// entry: BC stops at ||grad||_inf <= 1e-9 from two different starts (the
// full data's theta, zero) and its Hessian is at least l2 = 1e-4, so theta
// agrees to about 1e-5 (seen: 9e-7 of the largest entry).
TEST(FiniteBootstrap, ReplicateRewardsEqualFromScratchSolvesOfTheResamples) {
  const FiniteDataset data = Taxi(100, 5);
  const CrIrlOptions options = TaxiOptions(2, 17);
  auto boot = SolveFinite(data, &Features(), options);
  ASSERT_TRUE(boot.ok()) << boot.status();
  ASSERT_EQ(boot->bootstrap->failed_replicates, 0);
  const Vector& full = boot->reward;
  const Eigen::Index n = full.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Vector> on_full;
  for (int32_t b = 0; b < 2; ++b) {
    FiniteDataset resample = data;
    resample.episodes.clear();
    for (int32_t e : ResampleEpisodes(17, b, static_cast<int32_t>(data.episodes.size()))) {
      resample.episodes.push_back(data.episodes[e]);
    }
    auto r = SolveFinite(resample, &Features(), TaxiOptions(0, 0));
    ASSERT_TRUE(r.ok()) << r.status();
    Vector v = Vector::Constant(n, nan);
    for (size_t i = 0; i < r->pair_state.size(); ++i) {
      for (Eigen::Index j = 0; j < n; ++j) {
        if (boot->pair_state[j] == r->pair_state[i] && boot->pair_action[j] == r->pair_action[i]) {
          v(j) = r->reward(static_cast<Eigen::Index>(i));
        }
      }
    }
    double full_sq = 0.0, rep_sq = 0.0;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (std::isnan(v(j))) continue;
      full_sq += full(j) * full(j);
      rep_sq += v(j) * v(j);
    }
    on_full.push_back(v * std::sqrt(full_sq / rep_sq));
  }
  const double tolerance = 1e-5 * full.cwiseAbs().maxCoeff();
  int32_t compared = 0;
  double deviation = 0.0;
  for (Eigen::Index j = 0; j < n; ++j) {
    std::vector<double> values;
    for (const Vector& v : on_full) {
      if (!std::isnan(v(j))) values.push_back(v(j));
    }
    if (values.empty()) {
      EXPECT_TRUE(std::isnan(boot->bootstrap->lower(j))) << j;
      continue;
    }
    EXPECT_NEAR(boot->bootstrap->lower(j), Quantile(values, 0.05), tolerance) << j;
    EXPECT_NEAR(boot->bootstrap->upper(j), Quantile(values, 0.95), tolerance) << j;
    deviation = std::max({deviation, std::abs(boot->bootstrap->lower(j) - Quantile(values, 0.05)),
                          std::abs(boot->bootstrap->upper(j) - Quantile(values, 0.95))});
    ++compared;
  }
  std::cout << "fast-path replicates vs from-scratch solves: largest bound difference "
            << deviation << " (largest reward entry " << full.cwiseAbs().maxCoeff() << ")\n";
  EXPECT_GT(compared, n / 2);
}

// A replicate costs about the full solve up to its reward: below 0.1 s of
// those phases the replicates are polled only between them (no inner
// callback, so the solvers' library calls run inline).
TEST(PollReplicatesInside, CountsThePhasesUpToTheRewardAgainst100Ms) {
  EXPECT_FALSE(PollReplicatesInside({}));
  EXPECT_FALSE(PollReplicatesInside({{"bc", 0.03}, {"eco_q", 0.03}, {"select", 0.03}}));
  EXPECT_TRUE(PollReplicatesInside({{"bc", 0.04}, {"eco_r", 0.04}, {"hessian", 0.02}}));
  // Later phases (diagnostics, completion, the held-out folds) do not count.
  EXPECT_FALSE(PollReplicatesInside(
      {{"bc", 0.01}, {"diagnostics", 5.0}, {"completion", 5.0}, {"holdout", 5.0}, {"total", 9.0}}));
}

TEST(FiniteBootstrap, ShortSolvesPollTheirReplicatesOnlyBetweenThem) {
  const FiniteDataset data = Taxi(100, 5);
  std::vector<std::string> messages;
  auto r = SolveFinite(data, &Features(), TaxiOptions(6, 1), [&](const Progress& p) {
    if (p.phase == "bootstrap") messages.push_back(p.message);
    return true;
  });
  ASSERT_TRUE(r.ok()) << r.status();
  // Taxi-100 takes ~30 ms up to its reward on an idle machine; a loaded one
  // may take longer, so check the messages against the rule's answer.
  std::vector<std::string> between;
  for (int i = 1; i <= 6; ++i) between.push_back(absl::StrCat("replicate ", i, "/6"));
  if (!PollReplicatesInside(r->summary.seconds)) {
    EXPECT_EQ(messages, between);
  } else {
    EXPECT_GT(messages.size(), between.size()) << "inner phases are reported too";
  }
}

TEST(FiniteBootstrap, CancelInsideTheReplicatesStopsTheSolve) {
  const FiniteDataset data = Taxi(100, 5);
  int32_t bootstrap_polls = 0;
  auto r = SolveFinite(data, &Features(), TaxiOptions(50, 1), [&](const Progress& p) {
    if (p.phase != "bootstrap") return true;
    return ++bootstrap_polls < 4;  // stop inside the first or second replicate
  });
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kCancelled, HasSubstr("bootstrap")));
  EXPECT_EQ(bootstrap_polls, 4);
}

}  // namespace
}  // namespace crirl
