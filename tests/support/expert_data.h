// Seeded expert demonstrations for tests: the eps-Boltzmann Taxi expert
// (thesis 5.2) and the LQG's optimal linear-Gaussian policy (thesis 5.3),
// sampled per call or once per test binary (Cached*). Header-only; the test
// links crirl_envs and crirl_core.
#ifndef CRIRL_TESTS_SUPPORT_EXPERT_DATA_H_
#define CRIRL_TESTS_SUPPORT_EXPERT_DATA_H_

#include <cstdint>
#include <map>
#include <tuple>
#include <utility>

#include "absl/status/statusor.h"
#include "core/base/status_macros.h"
#include "core/continuous/continuous_dataset.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/trajectory.h"
#include "gtest/gtest.h"

namespace crirl::testutil {

struct TaxiExpertData {
  taxi::Expert expert;
  FiniteDataset data;
};

// taxi::MakeExpert with exploration `eps` (other options default) and
// `num_episodes` of its episodes at the thesis horizon, sampled with `seed`.
inline absl::StatusOr<TaxiExpertData> SampleTaxiExpert(double eps, int32_t num_episodes,
                                                       uint64_t seed) {
  taxi::ExpertOptions eo;
  eo.eps = eps;
  TaxiExpertData out;
  CRIRL_ASSIGN_OR_RETURN(out.expert, taxi::MakeExpert(eo));
  SamplingOptions so;
  so.num_episodes = num_episodes;
  so.horizon = taxi::kHorizon;
  so.seed = seed;
  CRIRL_ASSIGN_OR_RETURN(out.data, SampleEpisodes(out.expert.mdp, out.expert.policy, so));
  return out;
}

// The tests' LQG of state (and action) dimension `dim`: the thesis's 1D LQG
// (Table 5.1) for 1, the coupled 2D one (5.3.5) otherwise.
inline lqg::LqgSpec LqgSpecOfDim(int dim) {
  return dim == 1 ? lqg::Spec1D() : lqg::Spec2DCoupled();
}

// `num_episodes` LQG episodes of a ~ N(K* s, variance I), K* the optimal
// gain of `spec` (lqg::OptimalGain), sampled with `seed`.
inline absl::StatusOr<ContinuousDataset> SampleLqgExpert(const lqg::LqgSpec& spec,
                                                         double variance,
                                                         int32_t num_episodes, uint64_t seed) {
  CRIRL_ASSIGN_OR_RETURN(const Matrix gain, lqg::OptimalGain(spec));
  const Eigen::Index m = gain.rows();
  lqg::SamplingOptions so;
  so.num_episodes = num_episodes;
  so.seed = seed;
  return lqg::SampleEpisodes(spec, gain, variance * Matrix::Identity(m, m), so);
}

namespace internal {

// The value of make() (an absl::StatusOr) for `key`, made on the first call
// and kept for the life of the test binary; each caller's lambda type has
// its own cache. An error fails the test that asked first and leaves a
// default value.
template <typename Key, typename Make>
const auto& OncePerKey(const Key& key, Make make) {
  using Value = typename decltype(make())::value_type;
  static auto* cache = new std::map<Key, Value>();
  auto it = cache->find(key);
  if (it == cache->end()) {
    auto made = make();
    EXPECT_TRUE(made.ok()) << made.status();
    it = cache->emplace(key, made.ok() ? *std::move(made) : Value()).first;
  }
  return it->second;
}

}  // namespace internal

// SampleTaxiExpert / SampleLqgExpert (on LqgSpecOfDim(dim)) sampled once per
// argument list for the life of the test binary: the data that the tests of
// a file share. A sampling error fails the first test that asks and leaves
// an empty dataset.
inline const TaxiExpertData& CachedTaxiExpert(double eps, int32_t num_episodes, uint64_t seed) {
  return internal::OncePerKey(std::make_tuple(eps, num_episodes, seed),
                              [&] { return SampleTaxiExpert(eps, num_episodes, seed); });
}
inline const ContinuousDataset& CachedLqgExpert(int dim, double variance, int32_t num_episodes,
                                                uint64_t seed) {
  return internal::OncePerKey(std::make_tuple(dim, variance, num_episodes, seed), [&] {
    return SampleLqgExpert(LqgSpecOfDim(dim), variance, num_episodes, seed);
  });
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_EXPERT_DATA_H_
