#include "core/finite/visited_pairs.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/base/enum_names.h"

namespace crirl {

constexpr EnumName<OccupancyEstimator> kOccupancyEstimators[] = {
    {OccupancyEstimator::kStateTimesPolicy, "state-times-policy"},
    {OccupancyEstimator::kMonteCarlo, "monte-carlo"}};

std::string_view OccupancyEstimatorName(OccupancyEstimator e) {
  return NameIn(kOccupancyEstimators, e, "state-times-policy");
}

absl::StatusOr<OccupancyEstimator> ParseOccupancyEstimator(std::string_view name) {
  return ParseIn(kOccupancyEstimators, name, "occupancy: unknown estimator ", '\'');
}

VisitedPairs VisitedPairs::FromDataset(const FiniteDataset& dataset) {
  VisitedPairs vp;
  vp.num_actions_ = std::max<int64_t>(1, dataset.EffectiveNumActions());
  // Visit counts per (state, action), in (state, action) order: a dense
  // table when |S||A| is small (one pass, no per-step tree insertion),
  // otherwise an ordered map.
  std::vector<std::pair<std::pair<int32_t, int32_t>, int64_t>> counts;
  int32_t max_state = -1, min_id = 0, max_action = -1;
  for (const Episode& e : dataset.episodes) {
    for (const Step& s : e.steps) {
      max_state = std::max(max_state, s.state);
      max_action = std::max(max_action, s.action);
      min_id = std::min({min_id, s.state, s.action});
    }
  }
  const int64_t table_size = static_cast<int64_t>(max_state + 1) * vp.num_actions_;
  if (min_id >= 0 && max_action < vp.num_actions_ && table_size <= (int64_t{1} << 24)) {
    std::vector<int64_t> table(static_cast<size_t>(table_size), 0);
    for (const Episode& e : dataset.episodes)
      for (const Step& s : e.steps) ++table[static_cast<size_t>(s.state) * vp.num_actions_ + s.action];
    for (int64_t i = 0; i < table_size; ++i)
      if (table[i] > 0)
        counts.push_back({{static_cast<int32_t>(i / vp.num_actions_),
                           static_cast<int32_t>(i % vp.num_actions_)},
                          table[i]});
  } else {
    std::map<std::pair<int32_t, int32_t>, int64_t> tree;
    for (const Episode& e : dataset.episodes)
      for (const Step& s : e.steps) ++tree[{s.state, s.action}];
    counts.assign(tree.begin(), tree.end());
  }
  for (const auto& [sa, n] : counts) {
    const int32_t j = static_cast<int32_t>(vp.state_.size());
    vp.state_.push_back(sa.first);
    vp.action_.push_back(sa.second);
    vp.visits_.push_back(n);
    vp.index_[static_cast<int64_t>(sa.first) * vp.num_actions_ + sa.second] = j;
    auto& list = vp.by_state_[sa.first];
    if (list.empty()) vp.states_.push_back(sa.first);
    list.push_back(j);
  }
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(dataset.NumSteps());
  for (size_t e = 0; e < dataset.episodes.size(); ++e) {
    double discount = 1.0;
    for (const Step& s : dataset.episodes[e].steps) {
      triplets.emplace_back(vp.Find(s.state, s.action), static_cast<int>(e), discount);
      discount *= dataset.gamma;
    }
  }
  vp.gamma_visits_.resize(vp.size(), static_cast<int>(dataset.episodes.size()));
  vp.gamma_visits_.setFromTriplets(triplets.begin(), triplets.end());  // sums duplicates
  return vp;
}

int32_t VisitedPairs::Find(int32_t s, int32_t a) const {
  auto it = index_.find(static_cast<int64_t>(s) * num_actions_ + a);
  return it == index_.end() ? -1 : it->second;
}

const std::vector<int32_t>& VisitedPairs::PairsOfState(int32_t s) const {
  static const std::vector<int32_t> kEmpty;
  auto it = by_state_.find(s);
  return it == by_state_.end() ? kEmpty : it->second;
}

Vector EstimateOccupancy(const VisitedPairs& pairs, const FiniteDataset& dataset,
                         OccupancyEstimator estimator, ConstMatrixRef pi) {
  const double n_episodes = static_cast<double>(dataset.episodes.size());
  // Row sums of Gamma / N are the (4.8) estimates.
  Vector per_pair = pairs.discounted_visits() * Vector::Ones(pairs.discounted_visits().cols());
  per_pair /= n_episodes;
  if (estimator == OccupancyEstimator::kMonteCarlo) return per_pair;
  // (4.9): d_hat(s) = sum of the (4.8) estimates of s's pairs.
  Vector delta(pairs.size());
  for (int32_t s : pairs.states()) {
    double d = 0.0;
    for (int32_t j : pairs.PairsOfState(s)) d += per_pair(j);
    for (int32_t j : pairs.PairsOfState(s)) delta(j) = d * pi(s, pairs.action(j));
  }
  return delta;
}

}  // namespace crirl
