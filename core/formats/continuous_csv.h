// CSV file formats of the crirl client for continuous domains (LQG, Car on
// the Hill): trajectories with vector states and actions, and query points
// at which a continuous reward model is evaluated.
//
// The lexical rules and the error style are those of core/formats/csv.h:
// "\n" or "\r\n" line ends, whitespace around fields ignored, an initial
// UTF-8 BOM ignored, blank lines and lines starting with '#' skipped, no
// quoting; reals are finite decimal or scientific numbers ("nan", "inf"
// rejected). Every parse error is InvalidArgument of the form
//   <source>:<line>:<column> (<column name>): <what>
// e.g. `lqg.csv:17:4 (state_1): "x" is not a number`; errors about the whole
// file read "<source>: <what>". The path overloads open the file (NotFound
// naming the path) and use the path as <source>. Writers return NotFound if
// the file cannot be created, Internal if writing fails.
//
// Vector columns. A d-dimensional state is the d columns state_0 ...
// state_{d-1}; an m-dimensional action is action_0 ... action_{m-1}. The
// dimensions are inferred from the header: the indices of each family must
// be exactly 0..d-1 (no gap, no duplicate, decimal without leading zeros);
// columns may appear in any order, though the writers emit them in index
// order. Both families need at least one column.
#ifndef CRIRL_CORE_FORMATS_CONTINUOUS_CSV_H_
#define CRIRL_CORE_FORMATS_CONTINUOUS_CSV_H_

#include <cstdint>
#include <vector>
#include <functional>
#include <istream>
#include <memory>
#include <ostream>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/continuous/continuous_dataset.h"

namespace crirl::formats {

// ---------------------------------------------------------------------------
// Which trajectory format a file holds.
//
// Looks at the header (the first non-blank, non-comment line): kContinuous
// when some column is named `state_<...>` or `action_<...>`, kFinite
// otherwise (including an empty file, which the finite reader then reports).
// NotFound if the file cannot be opened.
enum class TrajectoryFormat { kFinite, kContinuous };
absl::StatusOr<TrajectoryFormat> DetectTrajectoryFormat(const std::string& path);
TrajectoryFormat DetectTrajectoryFormat(std::istream& in);

// ---------------------------------------------------------------------------
// Continuous trajectories.
//
// Header (required):
//   episode,t,state_0,...,state_{d-1},action_0,...,action_{m-1}[,reward][,done]
// The grouping rules are those of the finite reader: each row is one step;
// the rows of an episode are contiguous and in time order (t = 0, 1, ...);
// an episode id that reappears after another episode is an error; ids are
// arbitrary integers (episodes are numbered in file order). State, action
// and reward values are finite reals. `reward` and `done` are optional;
// `done` is 0 or 1, and 1 only on the last row of an episode (it sets
// ContinuousEpisode::terminated). An unknown or duplicate column is an
// error.

struct ContinuousCsvOptions {
  // Copied into the dataset; 0 keeps ContinuousDataset's default (0.99).
  double gamma = 0.0;
};

// Parses the CSV, then runs ValidateContinuousDataset (its errors are
// prefixed with "<source>: ").
absl::StatusOr<ContinuousDataset> ReadContinuousTrajectories(
    std::istream& in, std::string_view source_name, const ContinuousCsvOptions& options = {});
absl::StatusOr<ContinuousDataset> ReadContinuousTrajectories(
    const std::string& path, const ContinuousCsvOptions& options = {});

// The same file read episode by episode, without holding the dataset: for
// streaming it (an upload) while it is parsed. Reads the text in memory
// (borrowed: it must outlive the reader), with the errors and the episodes of
// ReadContinuousTrajectories except ValidateContinuousDataset's, which on a
// file that parses can only concern the gamma the caller chooses.

class ContinuousCsvEpisodes {
 public:
  using EpisodeFn = std::function<absl::Status(const ContinuousEpisodeRows&)>;
  // Reads the header: its errors are ReadContinuousTrajectories'.
  static absl::StatusOr<std::unique_ptr<ContinuousCsvEpisodes>> Open(std::string_view text,
                                                                     std::string_view source);
  ~ContinuousCsvEpisodes();

  int32_t state_dim() const;
  int32_t action_dim() const;
  bool has_rewards() const;
  // The number of steps of the longest episode ReadEpisodes will produce when
  // the file parses (a scan of the episode column; rows with an unreadable id
  // do not count); computed for the header's horizon before streaming.
  int64_t LongestEpisode() const;
  // Bytes of the text read so far (for progress).
  int64_t bytes_read() const;
  // Reads the data rows, calling on_episode for every episode in file order
  // once its last row is read; the first error (the file's, as
  // ReadContinuousTrajectories reports it, or on_episode's) ends reading.
  // Once only (FailedPrecondition after).
  absl::Status ReadEpisodes(const EpisodeFn& on_episode);

 private:
  struct State;
  explicit ContinuousCsvEpisodes(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// Writes the header (state/action columns in index order, `reward` only
// when dataset.HasRewards(), `done` always), episodes numbered 0, 1, ...,
// done = 1 on the last row of a terminated episode, values in shortest
// round-trip form (reading back is bit-identical). gamma is not stored.
// InvalidArgument (naming the field) if ValidateContinuousDataset fails.
absl::Status WriteContinuousTrajectories(const ContinuousDataset& dataset, std::ostream& out);
absl::Status WriteContinuousTrajectories(const ContinuousDataset& dataset,
                                         const std::string& path);

// ---------------------------------------------------------------------------
// Query points.
//
// Header `state_0,...,state_{d-1},action_0,...,action_{m-1}` and an
// optional `done` (any order, no other column); one finite (s, a) pair per
// row; at least one row. `done` says how the queried transition ends (issue
// 23, KnnTerminalRewards in core/knn_reward.h): 0 it continues, 1 it enters
// the absorbing state (as done = 1 in a trajectory file), 2 it enters a
// terminal state outside the data; any other value is an error.

struct ContinuousPoints {
  Matrix states;   // num_points x state_dim
  Matrix actions;  // num_points x action_dim
  std::vector<uint8_t> done;  // num_points values in {0, 1, 2}, or empty: no done column
};

struct PointsCsvOptions {
  // When > 0, the header must have exactly this many state (action)
  // columns, e.g. the dimensions of the model that will evaluate the points.
  int32_t state_dim = 0;
  int32_t action_dim = 0;
};

absl::StatusOr<ContinuousPoints> ReadPoints(std::istream& in, std::string_view source_name,
                                            const PointsCsvOptions& options = {});
absl::StatusOr<ContinuousPoints> ReadPoints(const std::string& path,
                                            const PointsCsvOptions& options = {});

// Writes `state_0,...,action_0,...,reward` and one row per point (shortest
// round-trip form; a non-finite reward is written as "nan", "inf" or
// "-inf"). InvalidArgument if the shapes disagree (the three must have the
// same number of rows, states and actions at least one column).
absl::Status WriteEvaluatedPoints(ConstMatrixRef states, ConstMatrixRef actions,
                                  ConstVectorRef rewards, std::ostream& out);
absl::Status WriteEvaluatedPoints(ConstMatrixRef states, ConstMatrixRef actions,
                                  ConstVectorRef rewards, const std::string& path);

// The same with the bootstrap interval of each point (issue 25): columns
// `...,reward,lower,upper`, the names of the finite `reward eval` output and
// of EvaluateReward's lower / upper. InvalidArgument ("lower, upper") unless
// both have one entry per point.
absl::Status WriteEvaluatedPoints(ConstMatrixRef states, ConstMatrixRef actions,
                                  ConstVectorRef rewards, ConstVectorRef lower,
                                  ConstVectorRef upper, std::ostream& out);
absl::Status WriteEvaluatedPoints(ConstMatrixRef states, ConstMatrixRef actions,
                                  ConstVectorRef rewards, ConstVectorRef lower,
                                  ConstVectorRef upper, const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_CONTINUOUS_CSV_H_
