#include "core/formats/episode_arrays.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"

namespace crirl::formats {
namespace {

absl::string_view Av(std::string_view s) { return absl::string_view(s.data(), s.size()); }

bool IsIntegralColumn(const NumericArray& a) {
  return a.integral && (a.shape.size() == 1 || (a.shape.size() == 2 && a.shape[1] == 1));
}

// The kind of one space: declared, else by the data of the first episode.
enum class SpaceKind { kDiscrete, kBox };
SpaceKind KindOf(const SpaceInfo& space, const std::vector<RawEpisode>& episodes, bool observations) {
  if (space.discrete_n.has_value()) return SpaceKind::kDiscrete;
  if (space.box) return SpaceKind::kBox;
  for (const RawEpisode& e : episodes) {
    if (!IsIntegralColumn(observations ? e.observations : e.actions)) return SpaceKind::kBox;
  }
  return SpaceKind::kDiscrete;
}

absl::Status CheckRank(const NumericArray& a, const std::string& label) {
  if (a.shape.empty() || a.shape.size() > 2) {
    return absl::InvalidArgumentError(absl::StrCat(
        label, ": rank ", a.shape.size(),
        " array; crirl reads one row per step (rank 1 or 2: flatten image or nested "
        "observations first)"));
  }
  return absl::OkStatus();
}

// Number of steps of an episode: the action rows; observations may have one
// more (the final next-observation).
absl::StatusOr<int64_t> StepsOf(const RawEpisode& e) {
  const int64_t t = e.actions.rows();
  if (t == 0) return absl::InvalidArgumentError(absl::StrCat(e.actions_label, ": empty episode"));
  if (e.observations.rows() != t && e.observations.rows() != t + 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        e.observations_label, ": ", e.observations.rows(), " rows for ", t, " actions (",
        e.actions_label, "); expected ", t, " or ", t + 1));
  }
  if (e.rewards.has_value() && e.rewards->rows() != t) {
    return absl::InvalidArgumentError(absl::StrCat(e.rewards_label, ": ", e.rewards->rows(),
                                                   " rows for ", t, " actions"));
  }
  if (e.rewards.has_value() && e.rewards->cols() != 1) {
    return absl::InvalidArgumentError(
        absl::StrCat(e.rewards_label, ": ", e.rewards->cols(), " columns, expected 1"));
  }
  return t;
}

// Integer id in [0, size) (size 0: any non-negative id) after subtracting
// the space's start.
absl::StatusOr<int32_t> IdAt(const NumericArray& a, int64_t row, int64_t offset, int64_t start,
                             int64_t size, const std::string& label, std::string_view what) {
  const double v = a.values[row * a.cols()];
  if (!(std::isfinite(v) && v == std::floor(v))) {
    return absl::InvalidArgumentError(absl::StrCat(label, "[", row + offset, "]: ", FormatDouble(v),
                                                   " is not an integer ", Av(what), " id"));
  }
  const double id = v - static_cast<double>(start);
  const double limit = size > 0 ? static_cast<double>(size)
                                : static_cast<double>(std::numeric_limits<int32_t>::max());
  if (id < 0 || id >= limit) {
    return absl::InvalidArgumentError(absl::StrCat(
        label, "[", row + offset, "]: ", Av(what), " ", FormatDouble(v),
        size > 0 ? absl::StrCat(" is out of range [", start, ", ", start + size, ")")
                 : std::string(" is negative or too large")));
  }
  return static_cast<int32_t>(id);
}

absl::Status CheckFinite(const NumericArray& a, int64_t rows, int64_t offset,
                         const std::string& label) {
  for (int64_t r = 0; r < rows; ++r) {
    for (int64_t c = 0; c < a.cols(); ++c) {
      const double v = a.values[r * a.cols() + c];
      if (!std::isfinite(v)) {
        return absl::InvalidArgumentError(
            absl::StrCat(label, "[", r + offset, "]", a.shape.size() == 2 ? absl::StrCat("[", c, "]") : "",
                         ": ", FormatDouble(v), " is not finite"));
      }
    }
  }
  return absl::OkStatus();
}

absl::Status Prefixed(const absl::Status& st, std::string_view source) {
  if (st.ok()) return st;
  return absl::Status(st.code(), absl::StrCat(Av(source), ": ", st.message()));
}

// Resolves one finite size: given (options) and declared must agree, but
// for states one more than declared when that extra id is the absorbing
// state (gymnasium's Taxi-v3 is Discrete(500), crirl's Taxi has an absorbing
// state 500: --num-states 501 --absorbing-state 500).
absl::StatusOr<int64_t> ResolveSize(int32_t given, const SpaceInfo& space, std::string_view source,
                                    std::string_view flag, int64_t absorbing_state = -1) {
  if (given > 0 && space.discrete_n.has_value() && *space.discrete_n != given) {
    const int64_t n = *space.discrete_n;
    if (given == n + 1 && absorbing_state == n) return given;
    const std::string hint =
        given == n + 1 ? absl::StrCat(" (with --absorbing-state ", n, " the extra state is the absorbing one)") : "";
    return absl::InvalidArgumentError(absl::StrCat(Av(source), ": the file declares ", n,
                                                   " ", Av(flag.substr(6)), ", ", Av(flag), " says ",
                                                   given, hint));
  }
  if (given > 0) return given;
  return space.discrete_n.value_or(0);
}

}  // namespace

std::string FormatDouble(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

absl::StatusOr<TrajectoryData> BuildDataset(std::vector<RawEpisode> episodes,
                                            const SpaceInfo& observation_space,
                                            const SpaceInfo& action_space,
                                            const DatasetReadOptions& options,
                                            std::string_view source, double file_gamma) {
  if (episodes.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(Av(source), ": no episodes"));
  }
  for (const RawEpisode& e : episodes) {
    if (auto st = CheckRank(e.observations, e.observations_label); !st.ok()) return st;
    if (auto st = CheckRank(e.actions, e.actions_label); !st.ok()) return st;
    if (e.rewards.has_value()) {
      if (auto st = CheckRank(*e.rewards, e.rewards_label); !st.ok()) return st;
    }
  }
  const bool all_rewards = [&] {
    for (const RawEpisode& e : episodes) if (!e.rewards.has_value()) return false;
    return true;
  }();
  const double gamma = options.gamma != 0 ? options.gamma : (file_gamma > 0 ? file_gamma : 0.99);

  const SpaceKind obs_kind = KindOf(observation_space, episodes, /*observations=*/true);
  const SpaceKind act_kind = KindOf(action_space, episodes, /*observations=*/false);
  bool finite = obs_kind == SpaceKind::kDiscrete && act_kind == SpaceKind::kDiscrete;
  if (options.kind == DataKind::kContinuous) finite = false;
  if (options.kind == DataKind::kFinite && !finite) {
    return absl::InvalidArgumentError(absl::StrCat(
        Av(source), ": --kind finite needs integer (Discrete) observations and actions; the ",
        obs_kind == SpaceKind::kBox ? "observations" : "actions", " are real-valued (Box)"));
  }
  if (!finite && options.kind == DataKind::kAuto && obs_kind != act_kind) {
    return absl::InvalidArgumentError(absl::StrCat(
        Av(source), ": ", obs_kind == SpaceKind::kBox ? "Box" : "Discrete", " observations with ",
        act_kind == SpaceKind::kBox ? "Box" : "Discrete",
        " actions; crirl takes finite data (both Discrete) or continuous data (both Box; "
        "force it with --kind continuous)"));
  }

  if (finite) {
    absl::StatusOr<int64_t> num_states =
        ResolveSize(options.num_states, observation_space, source, "--num-states", options.absorbing_state);
    if (!num_states.ok()) return num_states.status();
    absl::StatusOr<int64_t> num_actions =
        ResolveSize(options.num_actions, action_space, source, "--num-actions");
    if (!num_actions.ok()) return num_actions.status();
    FiniteDataset d;
    d.num_states = static_cast<int32_t>(*num_states);
    d.num_actions = static_cast<int32_t>(*num_actions);
    d.gamma = gamma;
    d.episodes.reserve(episodes.size());
    for (const RawEpisode& e : episodes) {
      absl::StatusOr<int64_t> t = StepsOf(e);
      if (!t.ok()) return t.status();
      if (!IsIntegralColumn(e.observations) || !IsIntegralColumn(e.actions)) {
        const bool obs = !IsIntegralColumn(e.observations);
        const NumericArray& a = obs ? e.observations : e.actions;
        return absl::InvalidArgumentError(absl::StrCat(
            obs ? e.observations_label : e.actions_label, ": ", a.integral ? "" : "real-valued ",
            "array of shape (", a.rows(), a.shape.size() == 2 ? absl::StrCat(", ", a.cols()) : ",",
            ") where the Discrete space needs one integer id per step"));
      }
      Episode episode;
      episode.terminated = e.terminated;
      episode.steps.resize(*t);
      for (int64_t i = 0; i < *t; ++i) {
        absl::StatusOr<int32_t> s =
            IdAt(e.observations, i, e.observations_offset, observation_space.discrete_start,
                 *num_states, e.observations_label, "state");
        if (!s.ok()) return s.status();
        absl::StatusOr<int32_t> a = IdAt(e.actions, i, e.actions_offset, action_space.discrete_start,
                                         *num_actions, e.actions_label, "action");
        if (!a.ok()) return a.status();
        episode.steps[i].state = *s;
        episode.steps[i].action = *a;
        if (all_rewards) episode.steps[i].reward = e.rewards->values[i];
      }
      if (all_rewards) {
        if (auto st = CheckFinite(*e.rewards, *t, e.rewards_offset, e.rewards_label); !st.ok()) return st;
      }
      d.episodes.push_back(std::move(episode));
    }
    if (auto st = Prefixed(ValidateDataset(d), source); !st.ok()) return st;
    return TrajectoryData(std::move(d));
  }

  ContinuousDataset d;
  d.gamma = gamma;
  d.state_dim = static_cast<int32_t>(episodes[0].observations.cols());
  d.action_dim = static_cast<int32_t>(episodes[0].actions.cols());
  d.episodes.reserve(episodes.size());
  for (const RawEpisode& e : episodes) {
    absl::StatusOr<int64_t> t = StepsOf(e);
    if (!t.ok()) return t.status();
    if (e.observations.cols() != d.state_dim || e.actions.cols() != d.action_dim) {
      const bool obs = e.observations.cols() != d.state_dim;
      return absl::InvalidArgumentError(absl::StrCat(
          obs ? e.observations_label : e.actions_label, ": ",
          obs ? e.observations.cols() : e.actions.cols(), " columns, the first episode has ",
          obs ? d.state_dim : d.action_dim));
    }
    if (auto st = CheckFinite(e.observations, *t, e.observations_offset, e.observations_label); !st.ok()) {
      return st;
    }
    if (auto st = CheckFinite(e.actions, *t, e.actions_offset, e.actions_label); !st.ok()) return st;
    ContinuousEpisode episode;
    episode.terminated = e.terminated;
    episode.states.resize(*t, d.state_dim);
    episode.actions.resize(*t, d.action_dim);
    for (int64_t i = 0; i < *t; ++i) {
      for (int32_t c = 0; c < d.state_dim; ++c) episode.states(i, c) = e.observations.values[i * d.state_dim + c];
      for (int32_t c = 0; c < d.action_dim; ++c) episode.actions(i, c) = e.actions.values[i * d.action_dim + c];
    }
    if (all_rewards) {
      if (auto st = CheckFinite(*e.rewards, *t, e.rewards_offset, e.rewards_label); !st.ok()) return st;
      episode.rewards = Eigen::Map<const Vector>(e.rewards->values.data(), *t);
    }
    d.episodes.push_back(std::move(episode));
  }
  if (auto st = Prefixed(ValidateContinuousDataset(d), source); !st.ok()) return st;
  return TrajectoryData(std::move(d));
}

std::vector<RawEpisode> ToRawEpisodes(const TrajectoryData& data) {
  std::vector<RawEpisode> out;
  if (const auto* f = std::get_if<FiniteDataset>(&data)) {
    const bool rewards = f->HasRewards();
    for (const Episode& e : f->episodes) {
      RawEpisode r;
      const int64_t t = static_cast<int64_t>(e.steps.size());
      r.observations = {{t}, {}, true};
      r.actions = {{t}, {}, true};
      if (rewards) r.rewards = NumericArray{{t}, {}, false};
      for (const Step& s : e.steps) {
        r.observations.values.push_back(s.state);
        r.actions.values.push_back(s.action);
        if (rewards) r.rewards->values.push_back(s.reward);
      }
      r.terminated = e.terminated;
      out.push_back(std::move(r));
    }
    return out;
  }
  const auto& c = std::get<ContinuousDataset>(data);
  const bool rewards = c.HasRewards();
  for (const ContinuousEpisode& e : c.episodes) {
    RawEpisode r;
    const int64_t t = e.num_steps();
    r.observations = {{t, c.state_dim}, {}, false};
    r.actions = {{t, c.action_dim}, {}, false};
    for (int64_t i = 0; i < t; ++i) {
      for (int32_t j = 0; j < c.state_dim; ++j) r.observations.values.push_back(e.states(i, j));
      for (int32_t j = 0; j < c.action_dim; ++j) r.actions.values.push_back(e.actions(i, j));
    }
    if (rewards) r.rewards = NumericArray{{t}, std::vector<double>(e.rewards.data(), e.rewards.data() + t), false};
    r.terminated = e.terminated;
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace crirl::formats
