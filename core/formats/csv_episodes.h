// Grouping CSV rows into episodes, shared by the finite (csv.cc) and
// continuous (continuous_csv.cc) trajectory readers: the rows of an episode
// are contiguous, `t` counts 0, 1, 2, ... within it and `done` = 1 may stand
// only on its last row. Internal to core/formats.
#ifndef CRIRL_CORE_FORMATS_CSV_EPISODES_H_
#define CRIRL_CORE_FORMATS_CSV_EPISODES_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/formats/csv_lexer.h"

namespace crirl::formats::csv_internal {

// The episode, t and done fields of one row.
struct EpisodeKey {
  int64_t id = 0;
  int32_t t = 0;
  bool done = false;
};

class EpisodeGrouper {
 public:
  // `names` is the header (borrowed); the columns are field indices, with
  // `done_col` = -1 when the file has no done column.
  EpisodeGrouper(std::string_view source, const std::vector<std::string>& names, int episode_col,
                 int t_col, int done_col)
      : source_(source), names_(names), episode_col_(episode_col), t_col_(t_col),
        done_col_(done_col) {}

  // The data rows after the header, one call of on_row(line, fields, key)
  // each, in file order: `fields` holds the row's fields (one per header
  // column, reused between rows) and `key` its episode and t (SplitRow below);
  // on_row parses the rest of the row, done included (ParseDone: each reader
  // calls it where the order of its errors wants it), and places the row
  // (Add). The first error, SplitRow's or
  // on_row's, ends the loop; the caller then checks the reader
  // (FinishEpisodes).
  template <typename OnRow>
  absl::Status ForEachRow(LineReader& reader, const OnRow& on_row) {
    std::vector<std::string_view> fields;  // reused: no allocation per row
    while (reader.Next()) {
      EpisodeKey key;
      CRIRL_RETURN_IF_ERROR(SplitRow(reader, &fields, &key));
      CRIRL_RETURN_IF_ERROR(on_row(reader.line_number(), fields, key));
    }
    return absl::OkStatus();
  }

  // Parses the row's done field (0 or 1) into `key`; false without a done column.
  absl::Status ParseDone(int64_t line, const std::vector<std::string_view>& fields,
                         EpisodeKey* key) const {
    key->done = false;
    if (done_col_ < 0) return absl::OkStatus();
    int64_t value = 0;
    if (ParseInt64(fields[done_col_], &value) || (value != 0 && value != 1)) {
      return ErrorAt(line, done_col_, absl::StrCat(Quote(fields[done_col_]), " is not 0 or 1"));
    }
    key->done = value == 1;
    return absl::OkStatus();
  }

  // Places the row at `line` in an episode: true when it starts a new one
  // (the caller then closes the previous episode, if any, and opens one),
  // false when it continues the current one; an error when the episode
  // reappears, follows done = 1, or `t` is not the next step.
  absl::StatusOr<bool> Add(int64_t line, const EpisodeKey& key) {
    const bool new_episode = first_ || key.id != current_id_;
    if (new_episode) {
      if (const auto it = finished_.find(key.id); it != finished_.end()) {
        return ErrorAt(line, episode_col_,
                       absl::StrCat("episode ", key.id, " reappears after episode ", current_id_,
                                    "; the rows of an episode must be contiguous (episode ",
                                    key.id, " ended on line ", it->second, ")"));
      }
      if (!first_) finished_.emplace(current_id_, previous_line_);
      first_ = false;
      current_id_ = key.id;
      expected_t_ = 0;
    } else if (previous_done_) {
      return ErrorAt(previous_line_, done_col_,
                     absl::StrCat("done = 1 on a row that is not the last of episode ", key.id,
                                  " (line ", line, " continues the episode)"));
    }
    if (key.t != expected_t_) {
      return ErrorAt(line, t_col_,
                     absl::StrCat("expected t = ", expected_t_, " in episode ", key.id,
                                  new_episode ? " (its first row)" : "", ", got ", key.t));
    }
    ++expected_t_;
    previous_done_ = key.done;
    previous_line_ = line;
    return new_episode;
  }

  absl::Status ErrorAt(int64_t line, int col, std::string_view what) const {
    return FieldError(source_, line, static_cast<size_t>(col), names_[col], what);
  }

 private:
  // Splits the reader's current row into `fields`, checks that it has one
  // field per header column, and parses its episode and t into `key`.
  absl::Status SplitRow(const LineReader& reader, std::vector<std::string_view>* fields,
                        EpisodeKey* key) const {
    SplitFieldsInto(reader.text(), fields);
    CRIRL_RETURN_IF_ERROR(CheckFieldCount(source_, reader.line_number(), *fields, names_));
    return ParseIdAndT(reader.line_number(), *fields, key);
  }

  // Parses the row's episode and t fields into `key`.
  absl::Status ParseIdAndT(int64_t line, const std::vector<std::string_view>& fields,
                           EpisodeKey* key) const {
    if (auto error = ParseInt64(fields[episode_col_], &key->id)) {
      return ErrorAt(line, episode_col_, *error);
    }
    if (auto error = ParseInt32(fields[t_col_], &key->t)) return ErrorAt(line, t_col_, *error);
    return absl::OkStatus();
  }

  std::string_view source_;
  const std::vector<std::string>& names_;
  int episode_col_, t_col_, done_col_;
  std::unordered_map<int64_t, int64_t> finished_;  // episode id -> its last line
  bool first_ = true;
  int64_t current_id_ = 0;
  int64_t previous_line_ = 0;
  bool previous_done_ = false;
  int32_t expected_t_ = 0;
};

// The end of a trajectory file's data rows: the read error, or "no data
// rows (only a header)" when there were none; then close_last() (which
// hands over the last episode and may fail).
template <typename CloseLast>
absl::Status FinishEpisodes(LineReader& reader, std::string_view source, bool any_rows,
                            const CloseLast& close_last) {
  CRIRL_RETURN_IF_ERROR(EndOfDataRows(reader, source, any_rows));
  return close_last();
}

}  // namespace crirl::formats::csv_internal

#endif  // CRIRL_CORE_FORMATS_CSV_EPISODES_H_
