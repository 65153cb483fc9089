#include "core/generalization.h"

#include <cmath>
#include <iostream>
#include <limits>
#include <vector>

#include "core/continuous_crirl.h"
#include "core/envs/lqg.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/expert_data.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;

// J_R(k) of the 1D Gaussian policy N(k s, s2) under `model`'s reward, by
// Monte Carlo with common random numbers (the same seed for every k).
double ModelReturn(const KnnRewardModel& model, double k, double s2, uint64_t seed) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  lqg::SamplingOptions so;
  so.num_episodes = 100;
  so.seed = seed;
  const ContinuousDataset data =
      *lqg::SampleEpisodes(spec, Matrix::Constant(1, 1, k), Matrix::Constant(1, 1, s2), so);
  const Vector r = *model.Evaluate(data.StackedStates(), data.StackedActions());
  double total = 0.0;
  Eigen::Index row = 0;
  for (const ContinuousEpisode& e : data.episodes) {
    double discount = 1.0;
    for (Eigen::Index t = 0; t < e.num_steps(); ++t, ++row) {
      total += discount * r(row);
      discount *= spec.gamma;
    }
  }
  return total / so.num_episodes;
}

// The maximiser of ModelReturn over k = -1.2, -1.15, ..., 0.
double LandscapeArgmax(const KnnRewardModel& model, double s2, uint64_t seed) {
  double best = -std::numeric_limits<double>::infinity(), arg = 0.0;
  for (int i = -24; i <= 0; ++i) {
    const double j = ModelReturn(model, 0.05 * i, s2, seed);
    if (j > best) {
      best = j;
      arg = 0.05 * i;
    }
  }
  return arg;
}

TEST(Generalization, ExploreLandscapes) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  for (double s2 : {1.0, 0.01}) {
    for (uint64_t seed = 5000; seed < 5006; ++seed) {
      const ContinuousDataset data = *testutil::SampleLqgExpert(spec, s2, 20, seed);
      std::cout << "s2 " << s2 << " seed " << seed;
      const Matrix st = data.StackedStates();
      const double sd = std::sqrt((st.array() - st.mean()).square().mean());
      const int adapt = 0;
      (void)sd;
      for (Generalization g :
           {Generalization::kNone, Generalization::kScaledExtension, Generalization::kQBasisScaled, Generalization::kRewardBasisScaled}) {
        ContinuousCrIrlOptions o;
        o.covariance = Matrix::Constant(1, 1, s2);
        o.knn.penalty.enabled = true;
        o.generalize.method = g;
        auto r = SolveContinuous(data, o);
        ASSERT_TRUE(r.ok()) << r.status();
        const HoldoutDiagnostic& h = *r->summary.holdout;
        std::cout << " | " << (adapt ? "A " : "") << GeneralizationName(g) << " argmax "
                  << LandscapeArgmax(*r->model, s2, seed + 77) << " step " << h.heldout_step_norm
                  << (h.optimum_at_expert ? " at" : " not");
      }
      std::cout << "\n";
    }
  }
}

}  // namespace
}  // namespace crirl
