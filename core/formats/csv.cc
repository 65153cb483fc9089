// Just over 500 lines: the finite CSV formats (trajectories, features,
// theta, reward tables, query pairs) on the shared lexer, one reader and
// one writer each.
#include "core/formats/csv.h"

#include "core/formats/csv_episodes.h"
#include "core/formats/csv_lexer.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <system_error>
#include <unordered_map>
#include <utility>
#include <vector>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/base/status_macros.h"

namespace crirl::formats {
using namespace csv_internal;  // NOLINT: this file's own lexer
namespace {

// ---------------------------------------------------------------------------
// Trajectories.

enum TrajectoryColumn { kEpisode = 0, kT, kState, kAction, kReward, kDone, kNumColumns };
constexpr std::array<std::string_view, kNumColumns> kTrajectoryColumnNames = {
    "episode", "t", "state", "action", "reward", "done"};

std::optional<TrajectoryColumn> TrajectoryColumnByName(std::string_view name) {
  for (int c = 0; c < kNumColumns; ++c) {
    if (kTrajectoryColumnNames[c] == name) return static_cast<TrajectoryColumn>(c);
  }
  return std::nullopt;
}

}  // namespace

absl::StatusOr<FiniteDataset> ReadFiniteTrajectories(
    std::istream& in, std::string_view source, const TrajectoryCsvOptions& options) {
  LineReader reader(in);
  CRIRL_RETURN_IF_ERROR(ReadHeaderLine(reader, source));

  // Header.
  const int64_t header_line = reader.line_number();
  std::vector<std::string> header;
  // position[c] = 0-based field index of column c, or -1 if absent.
  std::array<int, kNumColumns> position;
  position.fill(-1);
  {
    const std::vector<std::string_view> names = SplitFields(reader.text());
    for (size_t i = 0; i < names.size(); ++i) {
      const std::string_view name = names[i];
      header.emplace_back(name);
      if (name.empty()) {
        return FieldError(source, header_line, i, "", "empty column name in the header");
      }
      const std::optional<TrajectoryColumn> column = TrajectoryColumnByName(name);
      if (!column) {
        return FieldError(
            source, header_line, i, name,
            absl::StrCat("unknown column ", Quote(name),
                         "; the columns are episode, t, state, action and optionally "
                         "reward, done",
                         LooksNumeric(name) ? " (the first row must be the header)" : ""));
      }
      if (position[*column] >= 0) {
        return FieldError(source, header_line, i, name,
                          absl::StrCat("duplicate column ", Quote(name),
                                       " (also column ", position[*column] + 1, ")"));
      }
      position[*column] = static_cast<int>(i);
    }
    for (TrajectoryColumn required : {kEpisode, kT, kState, kAction}) {
      if (position[required] < 0) {
        return FieldError(source, header_line, 0, "",
                          absl::StrCat("the header is missing the required column \"",
                                       Av(kTrajectoryColumnNames[required]),
                                       "\" (required: episode, t, state, action)"));
      }
    }
  }

  FiniteDataset dataset;
  dataset.num_states = options.num_states;
  dataset.num_actions = options.num_actions;
  if (options.gamma != 0.0) dataset.gamma = options.gamma;

  const int state_col = position[kState];
  const int action_col = position[kAction];
  const int reward_col = position[kReward];
  EpisodeGrouper grouper(source, header, position[kEpisode], position[kT], position[kDone]);

  // The current episode's steps, copied into it once it ends (one
  // allocation per episode rather than one per doubling).
  std::vector<Step> steps;
  auto close_episode = [&] { dataset.episodes.back().steps.assign(steps.begin(), steps.end()); };

  CRIRL_RETURN_IF_ERROR(grouper.ForEachRow(reader, [&](int64_t line,
                                                       const std::vector<std::string_view>& fields,
                                                       EpisodeKey& key) -> absl::Status {
    Step step;
    if (auto error = ParseInt32(fields[state_col], &step.state)) {
      return grouper.ErrorAt(line, state_col, *error);
    }
    if (auto error = ParseInt32(fields[action_col], &step.action)) {
      return grouper.ErrorAt(line, action_col, *error);
    }
    if (reward_col >= 0) {
      if (auto error = ParseFiniteDouble(fields[reward_col], &step.reward)) {
        return grouper.ErrorAt(line, reward_col, *error);
      }
    }
    CRIRL_RETURN_IF_ERROR(grouper.ParseDone(line, fields, &key));

    // Ids.
    auto check_id = [&](int col, int32_t value, int32_t size, std::string_view size_name)
        -> absl::Status {
      if (value < 0) return grouper.ErrorAt(line, col, absl::StrCat(value, " is negative"));
      if (size > 0 && value >= size) {
        return grouper.ErrorAt(line, col,
                               absl::StrCat(value, " is out of range [0, ", size, ") (",
                                            Av(size_name), " = ", size, ")"));
      }
      return absl::OkStatus();
    };
    CRIRL_RETURN_IF_ERROR(check_id(state_col, step.state, options.num_states, "num_states"));
    CRIRL_RETURN_IF_ERROR(
        check_id(action_col, step.action, options.num_actions, "num_actions"));

    CRIRL_ASSIGN_OR_RETURN(const bool new_episode, grouper.Add(line, key));
    if (new_episode) {
      if (!dataset.episodes.empty()) {
        close_episode();
        steps.clear();
      }
      dataset.episodes.emplace_back();
    }
    steps.push_back(step);
    dataset.episodes.back().terminated = key.done;
    return absl::OkStatus();
  }));
  CRIRL_RETURN_IF_ERROR(FinishEpisodes(reader, source, !dataset.episodes.empty(), [&] {
    close_episode();
    return absl::OkStatus();
  }));
  return Validated(source, std::move(dataset),
                   [](const FiniteDataset& d) { return ValidateDataset(d); });
}

absl::StatusOr<FiniteDataset> ReadFiniteTrajectories(const std::string& path,
                                                     const TrajectoryCsvOptions& options) {
  return ReadFile(path, [&](std::istream& in) {
    return ReadFiniteTrajectories(in, path, options);
  });
}

absl::Status WriteFiniteTrajectories(const FiniteDataset& dataset, std::ostream& out) {
  for (size_t i = 0; i < dataset.episodes.size(); ++i) {
    if (dataset.episodes[i].steps.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "episodes[", i, "].steps: episode has no steps and cannot be written"));
    }
  }
  const bool rewards = dataset.HasRewards();
  ChunkedWriter writer(out);
  std::string* buffer = writer.buffer();
  buffer->append(rewards ? "episode,t,state,action,reward,done\n"
                         : "episode,t,state,action,done\n");
  for (size_t i = 0; i < dataset.episodes.size(); ++i) {
    const Episode& episode = dataset.episodes[i];
    for (size_t t = 0; t < episode.steps.size(); ++t) {
      const Step& step = episode.steps[t];
      absl::StrAppend(buffer, i, ",", t, ",", step.state, ",", step.action, ",");
      if (rewards) {
        AppendDouble(step.reward, buffer);
        buffer->push_back(',');
      }
      const bool done = episode.terminated && t + 1 == episode.steps.size();
      buffer->append(done ? "1\n" : "0\n");
      writer.MaybeFlush();
    }
  }
  return writer.Finish();
}

absl::Status WriteFiniteTrajectories(const FiniteDataset& dataset, const std::string& path) {
  return WriteFile(path, [&](std::ostream& out) { return WriteFiniteTrajectories(dataset, out); });
}

// ---------------------------------------------------------------------------
// State features.

absl::StatusOr<Matrix> ReadStateFeatures(std::istream& in, std::string_view source,
                                         int32_t expected_num_states) {
  LineReader reader(in);
  CRIRL_RETURN_IF_ERROR(ReadHeaderLine(reader, source));
  const int64_t header_line = reader.line_number();
  std::vector<std::string> header;
  for (std::string_view name : SplitFields(reader.text())) header.emplace_back(name);
  if (header[0] != "state") {
    return FieldError(source, header_line, 0, header[0],
                      absl::StrCat("the first column of the header must be \"state\", got ",
                                   Quote(header[0]),
                                   LooksNumeric(header[0]) ? " (the first row must be the header)"
                                                           : ""));
  }
  if (header.size() < 2) {
    return FieldError(source, header_line, 1, "",
                      "the header has no feature columns after \"state\"");
  }
  for (size_t i = 1; i < header.size(); ++i) {
    if (header[i].empty()) {
      return FieldError(source, header_line, i, "", "empty column name in the header");
    }
  }
  const size_t num_features = header.size() - 1;

  std::vector<int32_t> states;
  std::vector<double> values;  // row-major, in file order
  std::unordered_map<int32_t, int64_t> line_of_state;
  int32_t max_state = -1;
  std::vector<std::string_view> fields;  // reused: no allocation per row
  while (reader.Next()) {
    const int64_t line = reader.line_number();
    SplitFieldsInto(reader.text(), &fields);
    CRIRL_RETURN_IF_ERROR(CheckFieldCount(source, line, fields, header));
    int32_t state = 0;
    if (auto error = ParseInt32(fields[0], &state)) {
      return FieldError(source, line, 0, header[0], *error);
    }
    if (state < 0) {
      return FieldError(source, line, 0, header[0], absl::StrCat(state, " is negative"));
    }
    if (expected_num_states > 0 && state >= expected_num_states) {
      return FieldError(source, line, 0, header[0],
                        absl::StrCat(state, " is out of range [0, ", expected_num_states,
                                     ") (num_states = ", expected_num_states, ")"));
    }
    if (const auto [it, inserted] = line_of_state.emplace(state, line); !inserted) {
      return FieldError(source, line, 0, header[0],
                        absl::StrCat("duplicate state ", state, " (first on line ",
                                     it->second, ")"));
    }
    for (size_t f = 0; f < num_features; ++f) {
      double value = 0.0;
      if (auto error = ParseFiniteDouble(fields[f + 1], &value)) {
        return FieldError(source, line, f + 1, header[f + 1], *error);
      }
      values.push_back(value);
    }
    states.push_back(state);
    max_state = std::max(max_state, state);
  }
  CRIRL_RETURN_IF_ERROR(EndOfDataRows(reader, source, !states.empty()));

  const int64_t num_states =
      expected_num_states > 0 ? expected_num_states : static_cast<int64_t>(max_state) + 1;
  if (static_cast<int64_t>(states.size()) != num_states) {
    // States are distinct and below num_states, so some id is missing; it is
    // among the first states.size() + 1 ids.
    std::vector<bool> present(states.size() + 1, false);
    for (int32_t s : states) {
      if (static_cast<size_t>(s) < present.size()) present[s] = true;
    }
    size_t missing = 0;
    while (present[missing]) ++missing;
    return FileError(
        source, absl::StrCat("state ", missing, " has no row; every state 0..",
                             num_states - 1, " needs exactly one (",
                             expected_num_states > 0
                                 ? absl::StrCat("num_states = ", expected_num_states)
                                 : absl::StrCat("inferred from the largest state id, ",
                                                max_state),
                             ")"));
  }

  Matrix features(num_states, static_cast<Eigen::Index>(num_features));
  for (size_t r = 0; r < states.size(); ++r) {
    for (size_t f = 0; f < num_features; ++f) {
      features(states[r], static_cast<Eigen::Index>(f)) = values[r * num_features + f];
    }
  }
  return features;
}

absl::StatusOr<Matrix> ReadStateFeatures(const std::string& path, int32_t expected_num_states) {
  return ReadFile(path, [&](std::istream& in) {
    return ReadStateFeatures(in, path, expected_num_states);
  });
}

namespace {

// Writes `state,<prefix>0,<prefix>1,...` and one row per state.
absl::Status WriteStateTable(ConstMatrixRef table, std::string_view prefix, bool finite_only,
                             std::ostream& out) {
  if (table.cols() == 0) {
    return absl::InvalidArgumentError("the table has no columns and cannot be written");
  }
  if (finite_only) {
    for (Eigen::Index s = 0; s < table.rows(); ++s) {
      for (Eigen::Index j = 0; j < table.cols(); ++j) {
        if (!std::isfinite(table(s, j))) {
          return absl::InvalidArgumentError(absl::StrCat(
              "entry (", s, ", ", j, ") is ", table(s, j), "; only finite values can be written"));
        }
      }
    }
  }
  ChunkedWriter writer(out);
  std::string* buffer = writer.buffer();
  buffer->append("state");
  for (Eigen::Index j = 0; j < table.cols(); ++j) absl::StrAppend(buffer, ",", Av(prefix), j);
  buffer->push_back('\n');
  for (Eigen::Index s = 0; s < table.rows(); ++s) {
    absl::StrAppend(buffer, s);
    for (Eigen::Index j = 0; j < table.cols(); ++j) {
      buffer->push_back(',');
      AppendDouble(table(s, j), buffer);
    }
    buffer->push_back('\n');
    writer.MaybeFlush();
  }
  return writer.Finish();
}

}  // namespace

absl::Status WriteStateFeatures(ConstMatrixRef features, std::ostream& out) {
  return WriteStateTable(features, "f", /*finite_only=*/true, out);
}

absl::Status WriteStateFeatures(ConstMatrixRef features, const std::string& path) {
  return WriteFile(path, [&](std::ostream& out) { return WriteStateFeatures(features, out); });
}

absl::Status WriteRewardTable(ConstMatrixRef reward, std::ostream& out) {
  return WriteStateTable(reward, "a", /*finite_only=*/false, out);
}

absl::Status WriteRewardTable(ConstMatrixRef reward, const std::string& path) {
  return WriteFile(path, [&](std::ostream& out) { return WriteRewardTable(reward, out); });
}

// ---------------------------------------------------------------------------
// Theta.

absl::StatusOr<Vector> ReadTheta(std::istream& in, std::string_view source) {
  LineReader reader(in);
  std::vector<double> values;
  size_t width = 0;
  int64_t first_line = 0;
  std::vector<std::string_view> fields;  // reused: no allocation per row
  while (reader.Next()) {
    const int64_t line = reader.line_number();
    SplitFieldsInto(reader.text(), &fields);
    if (width == 0) {
      width = fields.size();
      first_line = line;
    } else if (fields.size() != width) {
      const std::string what =
          absl::StrCat("the row has ", fields.size(), " values but line ", first_line, " has ",
                       width, "; all rows must have the same width");
      return FieldError(source, line, std::min(fields.size(), width), "", what);
    }
    for (size_t c = 0; c < fields.size(); ++c) {
      double value = 0.0;
      if (auto error = ParseFiniteDouble(fields[c], &value)) {
        return FieldError(source, line, c, "",
                          line == first_line && c == 0 && !LooksNumeric(fields[c])
                              ? absl::StrCat(*error, " (theta files have no header)")
                              : *error);
      }
      values.push_back(value);
    }
  }
  CRIRL_RETURN_IF_ERROR(reader.status(source));
  if (values.empty()) return FileError(source, "no data rows");
  Vector theta = Eigen::Map<const Vector>(values.data(), static_cast<Eigen::Index>(values.size()));
  return theta;
}

absl::StatusOr<Vector> ReadTheta(const std::string& path) {
  return ReadFile(path, [&](std::istream& in) { return ReadTheta(in, path); });
}

absl::Status WriteTheta(ConstVectorRef theta, std::ostream& out) {
  if (theta.size() == 0) {
    return absl::InvalidArgumentError("theta is empty and cannot be written");
  }
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    if (!std::isfinite(theta[i])) {
      return absl::InvalidArgumentError(absl::StrCat(
          "theta[", i, "] is ", theta[i], "; only finite values can be written"));
    }
  }
  ChunkedWriter writer(out);
  std::string* buffer = writer.buffer();
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    AppendDouble(theta[i], buffer);
    buffer->push_back('\n');
    writer.MaybeFlush();
  }
  return writer.Finish();
}

absl::Status WriteTheta(ConstVectorRef theta, const std::string& path) {
  return WriteFile(path, [&](std::ostream& out) { return WriteTheta(theta, out); });
}

// ------------------------------------------------------------ query pairs

absl::StatusOr<StateActionPairs> ReadStateActionPairs(std::istream& in,
                                                      std::string_view source) {
  LineReader lines(in);
  if (!lines.Next()) {
    CRIRL_RETURN_IF_ERROR(lines.status(source));
    return FileError(source, "no header (expected state,action)");
  }
  const std::vector<std::string_view> names = SplitFields(lines.text());
  std::vector<std::string> header;
  int state_col = -1, action_col = -1;
  for (size_t c = 0; c < names.size(); ++c) {
    int* slot = names[c] == "state" ? &state_col : names[c] == "action" ? &action_col : nullptr;
    if (slot == nullptr || *slot >= 0) {
      return FieldError(source, lines.line_number(), c, "",
                        absl::StrCat(slot == nullptr ? "unknown" : "duplicate", " column ",
                                     Quote(names[c]), " (expected state,action)"));
    }
    *slot = static_cast<int>(c);
    header.emplace_back(names[c]);
  }
  if (state_col < 0 || action_col < 0) {
    return FieldError(source, lines.line_number(), 0, "",
                      "the header needs columns state and action");
  }
  StateActionPairs out;
  std::vector<std::string_view> fields;  // reused: no allocation per row
  while (lines.Next()) {
    SplitFieldsInto(lines.text(), &fields);
    CRIRL_RETURN_IF_ERROR(CheckFieldCount(source, lines.line_number(), fields, header));
    for (int c : {state_col, action_col}) {
      int32_t value = 0;
      std::optional<std::string> error = ParseInt32(fields[c], &value);
      if (!error && value < 0) error = absl::StrCat(Quote(fields[c]), " is negative");
      if (error) return FieldError(source, lines.line_number(), c, header[c], *error);
      (c == state_col ? out.states : out.actions).push_back(value);
    }
  }
  CRIRL_RETURN_IF_ERROR(lines.status(source));
  if (out.states.empty()) return FileError(source, "no data rows");
  return out;
}

absl::StatusOr<StateActionPairs> ReadStateActionPairs(const std::string& path) {
  return ReadFile(path, [&](std::istream& in) { return ReadStateActionPairs(in, path); });
}

absl::Status WriteEvaluatedPairs(const StateActionPairs& pairs, ConstVectorRef rewards,
                                 std::ostream& out) {
  const size_t num_pairs = pairs.states.size();
  if (pairs.actions.size() != num_pairs || static_cast<size_t>(rewards.size()) != num_pairs) {
    return absl::InvalidArgumentError(absl::StrCat(
        "rewards: ", num_pairs, " states, ", pairs.actions.size(), " actions and ", rewards.size(),
        " rewards; all three must have one entry per pair"));
  }
  ChunkedWriter writer(out);
  std::string* buffer = writer.buffer();
  buffer->append("state,action,reward\n");
  for (size_t i = 0; i < num_pairs; ++i) {
    absl::StrAppend(buffer, pairs.states[i], ",", pairs.actions[i], ",");
    AppendDouble(rewards(static_cast<Eigen::Index>(i)), buffer);
    buffer->push_back('\n');
    writer.MaybeFlush();
  }
  return writer.Finish();
}

absl::Status WriteEvaluatedPairs(const StateActionPairs& pairs, ConstVectorRef rewards,
                                 const std::string& path) {
  return WriteFile(path,
                   [&](std::ostream& out) { return WriteEvaluatedPairs(pairs, rewards, out); });
}

}  // namespace crirl::formats
