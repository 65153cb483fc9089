// Bitwise comparisons for round-trip tests: a value written and read back
// must be the very same double (NaN payloads included), and a dataset the
// very same episodes.
#ifndef CRIRL_TESTS_SUPPORT_SAME_BITS_H_
#define CRIRL_TESTS_SUPPORT_SAME_BITS_H_

#include <cstdint>
#include <cstring>
#include <string>
#include <utility>

#include "absl/status/statusor.h"

#include "core/base/types.h"
#include "core/continuous/continuous_dataset.h"
#include "core/finite/trajectory.h"
#include "gtest/gtest.h"

namespace crirl::testutil {

inline bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

// Same shape and every entry SameBits; failures name `what`(i, j).
inline void ExpectSameBits(const Matrix& a, const Matrix& b, const std::string& what = "") {
  ASSERT_EQ(a.rows(), b.rows()) << what;
  ASSERT_EQ(a.cols(), b.cols()) << what;
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      EXPECT_TRUE(SameBits(a(i, j), b(i, j)))
          << what << "(" << i << ", " << j << "): " << a(i, j) << " vs " << b(i, j);
    }
  }
}

// The same episodes: terminated flags, states, actions, rewards SameBits
// (a missing reward, NaN, only matches the same NaN).
inline void ExpectSameEpisodes(const FiniteDataset& a, const FiniteDataset& b) {
  ASSERT_EQ(a.episodes.size(), b.episodes.size());
  for (size_t e = 0; e < a.episodes.size(); ++e) {
    EXPECT_EQ(a.episodes[e].terminated, b.episodes[e].terminated) << "episode " << e;
    ASSERT_EQ(a.episodes[e].steps.size(), b.episodes[e].steps.size()) << "episode " << e;
    for (size_t t = 0; t < a.episodes[e].steps.size(); ++t) {
      const Step& x = a.episodes[e].steps[t];
      const Step& y = b.episodes[e].steps[t];
      EXPECT_EQ(x.state, y.state) << e << "," << t;
      EXPECT_EQ(x.action, y.action) << e << "," << t;
      EXPECT_TRUE(SameBits(x.reward, y.reward))
          << e << "," << t << ": " << x.reward << " vs " << y.reward;
    }
  }
}

// The same dimensions and episodes: terminated flags, and states, actions
// and rewards ExpectSameBits.
inline void ExpectSameEpisodes(const ContinuousDataset& a, const ContinuousDataset& b) {
  EXPECT_EQ(a.state_dim, b.state_dim);
  EXPECT_EQ(a.action_dim, b.action_dim);
  ASSERT_EQ(a.episodes.size(), b.episodes.size());
  for (size_t e = 0; e < a.episodes.size(); ++e) {
    const std::string where = "episode " + std::to_string(e);
    EXPECT_EQ(a.episodes[e].terminated, b.episodes[e].terminated) << where;
    ExpectSameBits(a.episodes[e].states, b.episodes[e].states, where + " states");
    ExpectSameBits(a.episodes[e].actions, b.episodes[e].actions, where + " actions");
    ExpectSameBits(a.episodes[e].rewards, b.episodes[e].rewards, where + " rewards");
  }
}

// A seeded sampler called twice: both calls succeed and give the same
// episodes, the first a valid dataset with rewards of these sizes and
// discount; it is moved to *first for the caller's own checks.
template <typename Sample>
void ExpectReproducibleSample(const Sample& sample, int32_t state_dim, int32_t action_dim,
                              double gamma, ContinuousDataset* first) {
  absl::StatusOr<ContinuousDataset> a = sample();
  absl::StatusOr<ContinuousDataset> b = sample();
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok());
  ASSERT_TRUE(ValidateContinuousDataset(*a).ok());
  EXPECT_EQ(a->state_dim, state_dim);
  EXPECT_EQ(a->action_dim, action_dim);
  EXPECT_EQ(a->gamma, gamma);
  EXPECT_TRUE(a->HasRewards());
  ExpectSameEpisodes(*a, *b);
  *first = std::move(*a);
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_SAME_BITS_H_
