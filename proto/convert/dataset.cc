#include "proto/convert/dataset.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "proto/convert/field_error.h"

namespace crirl::convert {

// ------------------------------------------------------ stored -> core

absl::StatusOr<FiniteDataset> ToFiniteDataset(const v1::store::DatasetContent& content) {
  if (!content.header().has_finite()) {
    return Invalid("header.domain", "the dataset is not finite");
  }
  const v1::FiniteDomain& d = content.header().finite();
  FiniteDataset out;
  out.num_states = d.num_states();
  out.num_actions = d.num_actions();
  out.gamma = content.header().gamma();
  int64_t current = -1;
  for (const v1::FiniteStep& step : content.finite_steps()) {
    if (out.episodes.empty() || step.episode() != current) {
      out.episodes.emplace_back();
      current = step.episode();
    }
    Step s;
    s.state = step.state();
    s.action = step.action();
    if (step.has_reward()) s.reward = step.reward();
    out.episodes.back().steps.push_back(s);
    out.episodes.back().terminated = step.done();
  }
  CRIRL_RETURN_IF_ERROR(ValidateDataset(out));
  return out;
}

absl::StatusOr<ContinuousDataset> ToContinuousDataset(const v1::store::DatasetContent& content) {
  if (!content.header().has_continuous()) {
    return Invalid("header.domain", "the dataset is not continuous");
  }
  const int32_t sd = content.header().continuous().state_dim();
  const int32_t ad = content.header().continuous().action_dim();
  ContinuousDataset out;
  out.state_dim = sd;
  out.action_dim = ad;
  out.gamma = content.header().gamma();
  const auto& steps = content.continuous_steps();
  for (int begin = 0; begin < steps.size();) {
    int end = begin;
    while (end < steps.size() && steps[end].episode() == steps[begin].episode()) ++end;
    const int n = end - begin;
    ContinuousEpisode e;
    e.states.resize(n, sd);
    e.actions.resize(n, ad);
    const bool rewards = steps[begin].has_reward();
    if (rewards) e.rewards.resize(n);
    for (int i = 0; i < n; ++i) {
      const v1::ContinuousStep& s = steps[begin + i];
      if (s.state_size() != sd || s.action_size() != ad) {
        return Invalid(absl::StrCat("continuous_steps[", begin + i, "]"),
                       "dimensions do not match the header");
      }
      for (int k = 0; k < sd; ++k) e.states(i, k) = s.state(k);
      for (int k = 0; k < ad; ++k) e.actions(i, k) = s.action(k);
      if (rewards) {
        e.rewards(i) = s.has_reward() ? s.reward() : std::numeric_limits<double>::quiet_NaN();
      }
    }
    e.terminated = steps[end - 1].done();
    out.episodes.push_back(std::move(e));
    begin = end;
  }
  CRIRL_RETURN_IF_ERROR(ValidateContinuousDataset(out));
  return out;
}

Matrix StateFeatures(const v1::FiniteDomain& domain) {
  if (domain.state_features_size() == 0) return Matrix();
  const int rows = domain.state_features_size();
  const int cols = domain.state_features(0).values_size();
  Matrix m(rows, cols);
  for (int s = 0; s < rows; ++s) {
    const v1::FeatureRow& row = domain.state_features(s);
    for (int f = 0; f < cols; ++f) {
      m(s, f) = f < row.values_size() ? row.values(f) : 0.0;
    }
  }
  return m;
}

// ------------------------------------------------------ core -> upload

namespace {

void SetCommon(double gamma, int32_t horizon, const UploadHeaderOptions& options,
               v1::DatasetHeader* header) {
  header->set_gamma(gamma);
  header->set_horizon(horizon);
  for (const auto& [key, value] : options.metadata) (*header->mutable_metadata())[key] = value;
}

}  // namespace

v1::DatasetHeader ToFiniteHeader(const FiniteDataset& dataset,
                                 const UploadHeaderOptions& options) {
  v1::DatasetHeader header;
  v1::FiniteDomain* domain = header.mutable_finite();
  domain->set_num_states(dataset.EffectiveNumStates());
  domain->set_num_actions(dataset.EffectiveNumActions());
  if (options.features != nullptr) {
    const Matrix& features = *options.features;
    for (Eigen::Index s = 0; s < features.rows(); ++s) {
      v1::FeatureRow* row = domain->add_state_features();
      row->mutable_values()->Reserve(static_cast<int>(features.cols()));
      for (Eigen::Index f = 0; f < features.cols(); ++f) row->add_values(features(s, f));
    }
  }
  if (options.absorbing_state.has_value()) domain->set_absorbing_state(*options.absorbing_state);
  int32_t horizon = options.horizon;
  if (horizon == 0) {
    for (const Episode& e : dataset.episodes) {
      horizon = std::max(horizon, static_cast<int32_t>(e.steps.size()));
    }
  }
  SetCommon(dataset.gamma, horizon, options, &header);
  return header;
}

absl::StatusOr<v1::DatasetHeader> ToContinuousHeader(const ContinuousDataset& dataset,
                                                     const UploadHeaderOptions& options) {
  if (options.features != nullptr || options.absorbing_state.has_value()) {
    return absl::InvalidArgumentError(
        "features / absorbing_state: only finite datasets carry them");
  }
  v1::DatasetHeader header;
  header.mutable_continuous()->set_state_dim(dataset.state_dim);
  header.mutable_continuous()->set_action_dim(dataset.action_dim);
  int32_t horizon = options.horizon;
  if (horizon == 0) {
    for (const ContinuousEpisode& e : dataset.episodes) {
      horizon = std::max(horizon, static_cast<int32_t>(e.num_steps()));
    }
  }
  SetCommon(dataset.gamma, horizon, options, &header);
  return header;
}

void FillStep(const Episode& episode, int64_t t, v1::FiniteStep* out) {
  const Step& step = episode.steps[static_cast<size_t>(t)];
  out->set_state(step.state);
  out->set_action(step.action);
  if (!std::isnan(step.reward)) out->set_reward(step.reward);
}

void FillStep(const ContinuousEpisode& episode, int64_t t, v1::ContinuousStep* out) {
  for (Eigen::Index j = 0; j < episode.states.cols(); ++j) out->add_state(episode.states(t, j));
  for (Eigen::Index j = 0; j < episode.actions.cols(); ++j) out->add_action(episode.actions(t, j));
  if (episode.rewards.size() > t) out->set_reward(episode.rewards(t));
}

}  // namespace crirl::convert
