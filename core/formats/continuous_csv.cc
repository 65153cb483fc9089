// Just over 500 lines by choice: the continuous trajectory CSV in one place,
// its header grammar (indexed state_i / action_i families), the row reader
// both entry points share (the whole-file ReadContinuousTrajectories and the
// episode-at-a-time ContinuousCsvEpisodes that `crirl upload` streams from),
// so the two cannot drift apart in what they accept or how they word errors.
#include "core/formats/continuous_csv.h"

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
#include <map>
#include <optional>
#include <system_error>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl::formats {
using namespace csv_internal;  // NOLINT: the shared lexer
namespace {

// ---------------------------------------------------------------------------
// Headers with vector columns.

constexpr std::string_view kStatePrefix = "state_";
constexpr std::string_view kActionPrefix = "action_";

bool StartsWith(std::string_view text, std::string_view prefix) {
  return text.substr(0, prefix.size()) == prefix;
}

// The index of `state_<i>` / `action_<i>`: decimal, no sign, no leading zero.
std::optional<int32_t> ColumnIndex(std::string_view suffix) {
  if (suffix.empty() || suffix.size() > 9) return std::nullopt;
  if (suffix.size() > 1 && suffix.front() == '0') return std::nullopt;
  int32_t index = 0;
  for (char c : suffix) {
    if (c < '0' || c > '9') return std::nullopt;
    index = index * 10 + (c - '0');
  }
  return index;
}

enum ScalarColumn { kEpisode = 0, kT, kReward, kDone, kNumScalars };
constexpr std::array<std::string_view, kNumScalars> kScalarNames = {"episode", "t", "reward",
                                                                     "done"};

struct Header {
  std::vector<std::string> names;
  std::array<int, kNumScalars> scalar;  // field index, or -1 when absent
  std::vector<int> state;               // state[i] = field index of state_i
  std::vector<int> action;
};

// The field indices of one vector family, checked to be exactly 0..n-1.
absl::Status CollectFamily(std::string_view source, int64_t line, std::string_view family,
                           const std::map<int32_t, int>& by_index, std::vector<int>* positions) {
  const int32_t count = static_cast<int32_t>(by_index.size());
  if (count == 0) {
    return FieldError(source, line, 0, "",
                      absl::StrCat("the header has no ", Av(family), " columns (", Av(family),
                                   "_0, ", Av(family), "_1, ...)"));
  }
  positions->assign(count, -1);
  for (const auto& [index, field] : by_index) {
    if (index < count) (*positions)[index] = field;
  }
  for (int32_t i = 0; i < count; ++i) {
    if ((*positions)[i] >= 0) continue;
    // Indices are distinct, so one at or above `count` exists; the smallest
    // index above the gap is where the numbering breaks.
    const auto above = by_index.upper_bound(i);
    return FieldError(source, line, static_cast<size_t>(above->second),
                      absl::StrCat(Av(family), "_", above->first),
                      absl::StrCat(Av(family), "_", above->first, " without ", Av(family), "_", i,
                                   ": the ", Av(family), " columns must be numbered 0, 1, 2, ... "
                                   "without gaps"));
  }
  return absl::OkStatus();
}

// Parses a header of scalar columns (those allowed by `allowed`) and the
// state_<i> / action_<i> families. `columns_help` lists the valid columns
// for the unknown-column message.
absl::StatusOr<Header> ParseHeader(std::string_view source, int64_t line, std::string_view text,
                                   const std::array<bool, kNumScalars>& allowed,
                                   std::string_view columns_help) {
  Header header;
  header.scalar.fill(-1);
  std::map<int32_t, int> states, actions;
  const std::vector<std::string_view> names = SplitFields(text);
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string_view name = names[i];
    header.names.emplace_back(name);
    if (name.empty()) return FieldError(source, line, i, "", "empty column name in the header");
    int scalar = -1;
    for (int c = 0; c < kNumScalars; ++c) {
      if (allowed[c] && kScalarNames[c] == name) scalar = c;
    }
    if (scalar >= 0) {
      if (header.scalar[scalar] >= 0) {
        return FieldError(source, line, i, name,
                          absl::StrCat("duplicate column ", Quote(name), " (also column ",
                                       header.scalar[scalar] + 1, ")"));
      }
      header.scalar[scalar] = static_cast<int>(i);
      continue;
    }
    const bool is_state = StartsWith(name, kStatePrefix);
    const bool is_action = StartsWith(name, kActionPrefix);
    if (is_state || is_action) {
      const std::optional<int32_t> index =
          ColumnIndex(name.substr(is_state ? kStatePrefix.size() : kActionPrefix.size()));
      if (!index) {
        return FieldError(source, line, i, name,
                          absl::StrCat("bad column name ", Quote(name), ": the index after \"",
                                       is_state ? "state_" : "action_",
                                       "\" must be a decimal integer without leading zeros"));
      }
      std::map<int32_t, int>& family = is_state ? states : actions;
      if (const auto [it, inserted] = family.emplace(*index, static_cast<int>(i)); !inserted) {
        return FieldError(source, line, i, name,
                          absl::StrCat("duplicate column ", Quote(name), " (also column ",
                                       it->second + 1, ")"));
      }
      continue;
    }
    std::string hint;
    if (name == "state" || name == "action") {
      hint = " (\"state\" and \"action\" are the finite format's columns; continuous data has "
             "state_0, state_1, ... and action_0, action_1, ...)";
    } else if (LooksNumeric(name)) {
      hint = " (the first row must be the header)";
    }
    return FieldError(source, line, i, name,
                      absl::StrCat("unknown column ", Quote(name), "; the columns are ",
                                   Av(columns_help), hint));
  }
  for (int c : {kEpisode, kT}) {
    if (allowed[c] && header.scalar[c] < 0) {
      return FieldError(source, line, 0, "",
                        absl::StrCat("the header is missing the required column \"",
                                     Av(kScalarNames[c]), "\" (required: ", Av(columns_help),
                                     ")"));
    }
  }
  CRIRL_RETURN_IF_ERROR(CollectFamily(source, line, "state", states, &header.state));
  CRIRL_RETURN_IF_ERROR(CollectFamily(source, line, "action", actions, &header.action));
  return header;
}

// Row-major values -> rows x cols matrix.
Matrix FromRowMajor(const double* values, Eigen::Index rows, Eigen::Index cols) {
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      values, rows, cols);
}
Matrix FromRowMajor(const std::vector<double>& values, Eigen::Index cols) {
  const Eigen::Index rows = cols > 0 ? static_cast<Eigen::Index>(values.size()) / cols : 0;
  return FromRowMajor(values.data(), rows, cols);
}

void AppendVectorHeader(std::string* out, Eigen::Index state_dim, Eigen::Index action_dim) {
  for (Eigen::Index i = 0; i < state_dim; ++i) absl::StrAppend(out, i ? "," : "", "state_", i);
  for (Eigen::Index i = 0; i < action_dim; ++i) absl::StrAppend(out, ",action_", i);
}

}  // namespace

// ---------------------------------------------------------------------------
// Format detection.

TrajectoryFormat DetectTrajectoryFormat(std::istream& in) {
  LineReader reader(in);
  if (!reader.Next()) return TrajectoryFormat::kFinite;
  for (std::string_view name : SplitFields(reader.text())) {
    if (StartsWith(name, kStatePrefix) || StartsWith(name, kActionPrefix)) {
      return TrajectoryFormat::kContinuous;
    }
  }
  return TrajectoryFormat::kFinite;
}

absl::StatusOr<TrajectoryFormat> DetectTrajectoryFormat(const std::string& path) {
  std::ifstream file;
  CRIRL_RETURN_IF_ERROR(OpenForReading(path, &file));
  return DetectTrajectoryFormat(file);
}

// ---------------------------------------------------------------------------
// Trajectories.

namespace {

constexpr std::string_view kTrajectoryColumns =
    "episode, t, state_0.., action_0.. and optionally reward, done";

// The header of a trajectory file (the reader is at the header line).
absl::StatusOr<Header> ParseTrajectoryHeader(const LineReader& reader, std::string_view source) {
  return ParseHeader(source, reader.line_number(), reader.text(), {true, true, true, true},
                     kTrajectoryColumns);
}

// Reads the data rows after `header`, calling on_episode(rows) for every
// episode in file order once its last row has been read. The first error,
// the file's or on_episode's, ends reading.
template <typename OnEpisode>
absl::Status ReadEpisodeRows(LineReader& reader, std::string_view source, const Header& header,
                             const OnEpisode& on_episode) {
  const std::vector<std::string>& names = header.names;
  const int reward_col = header.scalar[kReward];
  EpisodeGrouper grouper(source, names, header.scalar[kEpisode], header.scalar[kT],
                         header.scalar[kDone]);

  // The current episode's values, row-major, until it ends (reused: the
  // buffers grow to the longest episode and no further).
  std::vector<double> states, actions, rewards;
  bool terminated = false;
  bool any_rows = false;
  auto close_episode = [&]() -> absl::Status {
    ContinuousEpisodeRows rows;
    rows.num_steps = static_cast<int64_t>(states.size() / header.state.size());
    rows.states = states.data();
    rows.actions = actions.data();
    rows.rewards = reward_col >= 0 ? rewards.data() : nullptr;
    rows.terminated = terminated;
    absl::Status status = on_episode(rows);
    states.clear();
    actions.clear();
    rewards.clear();
    return status;
  };

  CRIRL_RETURN_IF_ERROR(grouper.ForEachRow(reader, [&](int64_t line,
                                                       const std::vector<std::string_view>& fields,
                                                       EpisodeKey& key) -> absl::Status {
    CRIRL_RETURN_IF_ERROR(grouper.ParseDone(line, fields, &key));

    // Episode grouping (before the values, so that the previous episode is
    // closed before this row's values are collected).
    CRIRL_ASSIGN_OR_RETURN(const bool new_episode, grouper.Add(line, key));
    if (new_episode && any_rows) CRIRL_RETURN_IF_ERROR(close_episode());
    any_rows = true;

    for (const auto& [positions, values] :
         {std::pair{&header.state, &states}, std::pair{&header.action, &actions}}) {
      for (int col : *positions) {
        double value = 0.0;
        if (auto error = ParseFiniteDouble(fields[col], &value)) {
          return grouper.ErrorAt(line, col, *error);
        }
        values->push_back(value);
      }
    }
    if (reward_col >= 0) {
      double value = 0.0;
      if (auto error = ParseFiniteDouble(fields[reward_col], &value)) {
        return grouper.ErrorAt(line, reward_col, *error);
      }
      rewards.push_back(value);
    }
    terminated = key.done;
    return absl::OkStatus();
  }));
  return FinishEpisodes(reader, source, any_rows, close_episode);
}

// Rows -> the dataset's episode (column-major matrices).
void AppendEpisode(const ContinuousEpisodeRows& rows, ContinuousDataset* dataset) {
  ContinuousEpisode& episode = dataset->episodes.emplace_back();
  const Eigen::Index n = static_cast<Eigen::Index>(rows.num_steps);
  episode.states = FromRowMajor(rows.states, n, dataset->state_dim);
  episode.actions = FromRowMajor(rows.actions, n, dataset->action_dim);
  if (rows.rewards != nullptr) episode.rewards = Eigen::Map<const Vector>(rows.rewards, n);
  episode.terminated = rows.terminated;
}

}  // namespace

absl::StatusOr<ContinuousDataset> ReadContinuousTrajectories(std::istream& in,
                                                             std::string_view source,
                                                             const ContinuousCsvOptions& options) {
  LineReader reader(in);
  CRIRL_RETURN_IF_ERROR(ReadHeaderLine(reader, source));
  CRIRL_ASSIGN_OR_RETURN(const Header header, ParseTrajectoryHeader(reader, source));
  ContinuousDataset dataset;
  dataset.state_dim = static_cast<int32_t>(header.state.size());
  dataset.action_dim = static_cast<int32_t>(header.action.size());
  if (options.gamma != 0.0) dataset.gamma = options.gamma;
  CRIRL_RETURN_IF_ERROR(
      ReadEpisodeRows(reader, source, header, [&](const ContinuousEpisodeRows& rows) {
        AppendEpisode(rows, &dataset);
        return absl::OkStatus();
      }));
  return Validated(source, std::move(dataset), ValidateContinuousDataset);
}

absl::StatusOr<ContinuousDataset> ReadContinuousTrajectories(const std::string& path,
                                                             const ContinuousCsvOptions& options) {
  return ReadFile(path, [&](std::istream& in) {
    return ReadContinuousTrajectories(in, path, options);
  });
}

// ---------------------------------------------------------------------------
// Episode by episode.

struct ContinuousCsvEpisodes::State {
  State(std::string_view text, std::string source)
      : source(std::move(source)), text_size(text.size()), reader(text) {}
  std::string source;
  size_t text_size;
  LineReader reader;  // at the header line until ReadEpisodes
  Header header;
  bool read = false;
};

ContinuousCsvEpisodes::ContinuousCsvEpisodes(std::unique_ptr<State> state)
    : state_(std::move(state)) {}
ContinuousCsvEpisodes::~ContinuousCsvEpisodes() = default;

absl::StatusOr<std::unique_ptr<ContinuousCsvEpisodes>> ContinuousCsvEpisodes::Open(
    std::string_view text, std::string_view source) {
  auto state = std::make_unique<State>(text, std::string(source));
  CRIRL_RETURN_IF_ERROR(ReadHeaderLine(state->reader, state->source));
  CRIRL_ASSIGN_OR_RETURN(state->header, ParseTrajectoryHeader(state->reader, state->source));
  return std::unique_ptr<ContinuousCsvEpisodes>(new ContinuousCsvEpisodes(std::move(state)));
}

int32_t ContinuousCsvEpisodes::state_dim() const {
  return static_cast<int32_t>(state_->header.state.size());
}
int32_t ContinuousCsvEpisodes::action_dim() const {
  return static_cast<int32_t>(state_->header.action.size());
}
bool ContinuousCsvEpisodes::has_rewards() const { return state_->header.scalar[kReward] >= 0; }

int64_t ContinuousCsvEpisodes::LongestEpisode() const {
  // Runs of rows with the same episode id, as the reader groups them; rows
  // it would reject end a run here and fail in ReadEpisodes.
  LineReader reader(state_->reader.rest());
  const size_t episode_col = static_cast<size_t>(state_->header.scalar[kEpisode]);
  int64_t longest = 0, run = 0, current = 0;
  while (reader.Next()) {
    std::string_view text = reader.text();
    for (size_t i = 0; i < episode_col; ++i) {
      const size_t comma = text.find(',');
      text.remove_prefix(comma == std::string_view::npos ? text.size() : comma + 1);
    }
    int64_t id = 0;
    const bool ok = !ParseInt64(Trim(text.substr(0, text.find(','))), &id).has_value();
    if (ok && run > 0 && id == current) {
      ++run;
    } else {
      run = ok ? 1 : 0;
      current = id;
    }
    longest = std::max(longest, run);
  }
  return longest;
}

int64_t ContinuousCsvEpisodes::bytes_read() const {
  return static_cast<int64_t>(state_->text_size - state_->reader.rest().size());
}

absl::Status ContinuousCsvEpisodes::ReadEpisodes(const EpisodeFn& on_episode) {
  if (state_->read) return absl::FailedPreconditionError("ReadEpisodes: called twice");
  state_->read = true;
  return ReadEpisodeRows(state_->reader, state_->source, state_->header, on_episode);
}

absl::Status WriteContinuousTrajectories(const ContinuousDataset& dataset, std::ostream& out) {
  CRIRL_RETURN_IF_ERROR(ValidateContinuousDataset(dataset));
  const bool rewards = dataset.HasRewards();
  ChunkedWriter writer(out);
  std::string* buffer = writer.buffer();
  buffer->append("episode,t,");
  AppendVectorHeader(buffer, dataset.state_dim, dataset.action_dim);
  buffer->append(rewards ? ",reward,done\n" : ",done\n");
  for (size_t i = 0; i < dataset.episodes.size(); ++i) {
    const ContinuousEpisode& episode = dataset.episodes[i];
    for (Eigen::Index t = 0; t < episode.num_steps(); ++t) {
      absl::StrAppend(buffer, i, ",", t);
      for (Eigen::Index j = 0; j < dataset.state_dim; ++j) {
        buffer->push_back(',');
        AppendDouble(episode.states(t, j), buffer);
      }
      for (Eigen::Index j = 0; j < dataset.action_dim; ++j) {
        buffer->push_back(',');
        AppendDouble(episode.actions(t, j), buffer);
      }
      if (rewards) {
        buffer->push_back(',');
        AppendDouble(episode.rewards(t), buffer);
      }
      const bool done = episode.terminated && t + 1 == episode.num_steps();
      buffer->append(done ? ",1\n" : ",0\n");
      writer.MaybeFlush();
    }
  }
  return writer.Finish();
}

absl::Status WriteContinuousTrajectories(const ContinuousDataset& dataset,
                                         const std::string& path) {
  return WriteFile(path,
                   [&](std::ostream& out) { return WriteContinuousTrajectories(dataset, out); });
}

// ---------------------------------------------------------------------------
// Query points.

absl::StatusOr<ContinuousPoints> ReadPoints(std::istream& in, std::string_view source,
                                            const PointsCsvOptions& options) {
  LineReader reader(in);
  CRIRL_RETURN_IF_ERROR(ReadHeaderLine(reader, source));
  const int64_t header_line = reader.line_number();
  CRIRL_ASSIGN_OR_RETURN(const Header header,
                         ParseHeader(source, header_line, reader.text(),
                                     {false, false, false, true},
                                     "state_0.., action_0.. and optionally done"));
  for (const auto& [family, positions, expected] :
       {std::tuple{"state", &header.state, options.state_dim},
        std::tuple{"action", &header.action, options.action_dim}}) {
    const int32_t count = static_cast<int32_t>(positions->size());
    if (expected > 0 && count != expected) {
      // Too many: point at the first extra column; too few: at column 1.
      const size_t column = count > expected ? static_cast<size_t>((*positions)[expected]) : 0;
      return FieldError(source, header_line, column,
                        count > expected ? absl::StrCat(family, "_", expected) : "",
                        absl::StrCat("the header has ", count, " ", family,
                                     count == 1 ? " column" : " columns", ", expected ", family,
                                     "_dim = ", expected));
    }
  }
  const Eigen::Index state_dim = static_cast<Eigen::Index>(header.state.size());
  const Eigen::Index action_dim = static_cast<Eigen::Index>(header.action.size());
  std::vector<double> states, actions;
  std::vector<uint8_t> done;
  const int done_col = header.scalar[kDone];
  std::vector<std::string_view> fields;  // reused: no allocation per row
  while (reader.Next()) {
    const int64_t line = reader.line_number();
    SplitFieldsInto(reader.text(), &fields);
    CRIRL_RETURN_IF_ERROR(CheckFieldCount(source, line, fields, header.names));
    if (done_col >= 0) {
      int64_t value = 0;
      if (ParseInt64(Trim(fields[done_col]), &value) || value < 0 || value > 2) {
        return FieldError(source, line, static_cast<size_t>(done_col), "done",
                          absl::StrCat(Quote(Trim(fields[done_col])),
                                       " is not 0, 1 or 2 (0 = continues, 1 = enters the "
                                       "absorbing state, 2 = another terminal state)"));
      }
      done.push_back(static_cast<uint8_t>(value));
    }
    for (const auto& [positions, values] :
         {std::pair{&header.state, &states}, std::pair{&header.action, &actions}}) {
      for (int col : *positions) {
        double value = 0.0;
        if (auto error = ParseFiniteDouble(fields[col], &value)) {
          return FieldError(source, line, static_cast<size_t>(col), header.names[col], *error);
        }
        values->push_back(value);
      }
    }
  }
  CRIRL_RETURN_IF_ERROR(EndOfDataRows(reader, source, !states.empty()));
  ContinuousPoints points;
  points.states = FromRowMajor(states, state_dim);
  points.actions = FromRowMajor(actions, action_dim);
  points.done = std::move(done);
  return points;
}

absl::StatusOr<ContinuousPoints> ReadPoints(const std::string& path,
                                            const PointsCsvOptions& options) {
  return ReadFile(path, [&](std::istream& in) { return ReadPoints(in, path, options); });
}

namespace {

// WriteEvaluatedPoints, with lower / upper columns when `interval`.
absl::Status WriteEvaluated(ConstMatrixRef states, ConstMatrixRef actions, ConstVectorRef rewards,
                            const std::pair<ConstVectorRef, ConstVectorRef>* interval,
                            std::ostream& out) {
  if (states.cols() == 0 || actions.cols() == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "states, actions: ", states.cols(), " and ", actions.cols(),
        " columns; both need at least one"));
  }
  if (actions.rows() != states.rows() || rewards.size() != states.rows()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "rewards: ", states.rows(), " states, ", actions.rows(), " actions and ", rewards.size(),
        " rewards; all three must have one entry per point"));
  }
  if (interval != nullptr &&
      (interval->first.size() != states.rows() || interval->second.size() != states.rows())) {
    return absl::InvalidArgumentError(absl::StrCat(
        "lower, upper: ", interval->first.size(), " and ", interval->second.size(),
        " entries for ", states.rows(), " points; both need one per point"));
  }
  ChunkedWriter writer(out);
  std::string* buffer = writer.buffer();
  AppendVectorHeader(buffer, states.cols(), actions.cols());
  buffer->append(interval != nullptr ? ",reward,lower,upper\n" : ",reward\n");
  for (Eigen::Index i = 0; i < states.rows(); ++i) {
    for (Eigen::Index j = 0; j < states.cols(); ++j) {
      if (j > 0) buffer->push_back(',');
      AppendDouble(states(i, j), buffer);
    }
    for (Eigen::Index j = 0; j < actions.cols(); ++j) {
      buffer->push_back(',');
      AppendDouble(actions(i, j), buffer);
    }
    buffer->push_back(',');
    AppendDouble(rewards(i), buffer);  // to_chars spells non-finite as nan / inf / -inf
    if (interval != nullptr) {
      buffer->push_back(',');
      AppendDouble(interval->first(i), buffer);
      buffer->push_back(',');
      AppendDouble(interval->second(i), buffer);
    }
    buffer->push_back('\n');
    writer.MaybeFlush();
  }
  return writer.Finish();
}

}  // namespace

absl::Status WriteEvaluatedPoints(ConstMatrixRef states, ConstMatrixRef actions,
                                  ConstVectorRef rewards, std::ostream& out) {
  return WriteEvaluated(states, actions, rewards, nullptr, out);
}

absl::Status WriteEvaluatedPoints(ConstMatrixRef states, ConstMatrixRef actions,
                                  ConstVectorRef rewards, const std::string& path) {
  return WriteFile(path, [&](std::ostream& out) {
    return WriteEvaluatedPoints(states, actions, rewards, out);
  });
}

absl::Status WriteEvaluatedPoints(ConstMatrixRef states, ConstMatrixRef actions,
                                  ConstVectorRef rewards, ConstVectorRef lower,
                                  ConstVectorRef upper, std::ostream& out) {
  const std::pair<ConstVectorRef, ConstVectorRef> interval(lower, upper);
  return WriteEvaluated(states, actions, rewards, &interval, out);
}

absl::Status WriteEvaluatedPoints(ConstMatrixRef states, ConstMatrixRef actions,
                                  ConstVectorRef rewards, ConstVectorRef lower,
                                  ConstVectorRef upper, const std::string& path) {
  return WriteFile(path, [&](std::ostream& out) {
    return WriteEvaluatedPoints(states, actions, rewards, lower, upper, out);
  });
}

}  // namespace crirl::formats
