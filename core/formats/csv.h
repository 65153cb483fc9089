// CSV file formats of the crirl client: expert trajectories, state features,
// reward parameters (theta) and reward tables.
//
// Common lexical rules for every reader:
//   * Lines end in "\n" or "\r\n"; trailing whitespace on a line and
//     whitespace around each field are ignored. A UTF-8 byte-order mark at
//     the start of the input is ignored.
//   * Blank lines are skipped. Lines whose first non-blank character is '#'
//     are comments and are skipped (a '#' after data on a line is NOT a
//     comment).
//   * Fields are separated by ','. There is no quoting or escaping; no field
//     of these formats ever needs it.
//   * Integers are decimal (optional sign); "3.5" or "3e0" is not an integer.
//     Reals are decimal or scientific notation as accepted by
//     std::from_chars; "nan" and "inf" are rejected.
//
// Every parse error is InvalidArgument and starts with
// "<source>:<line>:<column>", where <line> is the 1-based physical line and
// <column> the 1-based CSV column (field) number, followed by the column name
// in parentheses when the format has a header, e.g.
//   demo.csv:17:3 (state): "x" is not an integer
// Errors about a whole line (wrong number of fields, a header missing a
// required column) point at the first field that is missing or extra (or at
// column 1). Errors about the file as a whole ("no data rows", a missing
// state id) have the form "<source>: <what>".
//
// The path overloads open the file (NotFound, naming the path, if it cannot
// be opened) and use the path as <source>. Writers return NotFound if the
// output file cannot be created and Internal if writing fails.
#ifndef CRIRL_CORE_FORMATS_CSV_H_
#define CRIRL_CORE_FORMATS_CSV_H_

#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/finite/trajectory.h"

namespace crirl::formats {

// ---------------------------------------------------------------------------
// Trajectories.
//
// Header (required, columns in any order):
//   episode,t,state,action[,reward][,done]
// `reward` and `done` are optional; an unknown or duplicate column is an
// error. Each row is one step. Rows of one episode are contiguous and in time
// order: `t` runs 0, 1, 2, ... within an episode, a new `episode` id starts a
// new episode, and an id that reappears after another episode is an error.
// Episode ids are arbitrary integers (their values are not kept; episodes are
// numbered in file order). `state` and `action` are non-negative 32-bit
// integers, below num_states / num_actions when those are known. `reward` is
// a finite real. `done` is 0 or 1, and 1 is allowed only on the last row of
// an episode; it sets Episode::terminated.

struct TrajectoryCsvOptions {
  // Copied into the dataset; 0 means unknown (ids only need to be >= 0).
  int32_t num_states = 0;
  int32_t num_actions = 0;
  // Copied into the dataset; 0 means unknown, keeping FiniteDataset's
  // default (0.99).
  double gamma = 0.0;
};

// Parses the trajectory CSV and then runs ValidateDataset on the result.
absl::StatusOr<FiniteDataset> ReadFiniteTrajectories(
    std::istream& in, std::string_view source_name,
    const TrajectoryCsvOptions& options = {});
absl::StatusOr<FiniteDataset> ReadFiniteTrajectories(
    const std::string& path, const TrajectoryCsvOptions& options = {});

// Writes the header `episode,t,state,action,reward,done` (the `reward` column
// only when dataset.HasRewards()), episodes numbered 0, 1, ... and `done` = 1
// on the last row of a terminated episode. num_states, num_actions and gamma
// are not stored. InvalidArgument if an episode has no steps (it could not be
// represented).
absl::Status WriteFiniteTrajectories(const FiniteDataset& dataset,
                                     std::ostream& out);
absl::Status WriteFiniteTrajectories(const FiniteDataset& dataset,
                                     const std::string& path);

// ---------------------------------------------------------------------------
// State features.
//
// Header `state,<name>,<name>,...`: the first column must be named `state`,
// the names of the (at least one) feature columns are free. One row per
// state, rows in any order, every state 0..S-1 exactly once; feature values
// are finite reals. Returns the S x F matrix (row s = features of state s).
// S is `expected_num_states` when it is > 0 (a state id >= it is an error),
// otherwise max state id + 1.
absl::StatusOr<Matrix> ReadStateFeatures(std::istream& in,
                                         std::string_view source_name,
                                         int32_t expected_num_states = 0);
absl::StatusOr<Matrix> ReadStateFeatures(const std::string& path,
                                         int32_t expected_num_states = 0);

// Writes header `state,f0,f1,...` and one row per state. InvalidArgument if
// the matrix has no columns or a non-finite entry.
absl::Status WriteStateFeatures(ConstMatrixRef features, std::ostream& out);
absl::Status WriteStateFeatures(ConstMatrixRef features,
                                const std::string& path);

// ---------------------------------------------------------------------------
// Reward parameters theta.
//
// Either one value per line, or a row-major matrix (comma-separated rows, all
// of the same width), flattened row-major. There is NO header line: a header
// is reported as a non-number at line 1. Values are finite reals.
absl::StatusOr<Vector> ReadTheta(std::istream& in, std::string_view source_name);
absl::StatusOr<Vector> ReadTheta(const std::string& path);

// Writes one value per line in shortest round-trip form (reading it back is
// bit-identical). InvalidArgument if theta is empty or has a non-finite entry.
absl::Status WriteTheta(ConstVectorRef theta, std::ostream& out);
absl::Status WriteTheta(ConstVectorRef theta, const std::string& path);

// ---------------------------------------------------------------------------
// Reward table R(s, a).
//
// Writes header `state,a0,a1,...` and one row `s,R(s,0),R(s,1),...` per state
// (shortest round-trip form). Non-finite entries are written as "nan", "inf"
// or "-inf". A table with only finite entries reads back bit-identically with
// ReadStateFeatures. InvalidArgument if the matrix has no columns.
absl::Status WriteRewardTable(ConstMatrixRef reward, std::ostream& out);
absl::Status WriteRewardTable(ConstMatrixRef reward, const std::string& path);

// ---------------------------------------------------------------------------
// (state, action) query pairs, e.g. for `crirl reward eval --points`.
//
// Header `state,action` required (columns in either order, other columns are
// errors), then one non-negative integer pair per row; the lexical rules
// above. InvalidArgument "file:line:column (name): what" on any error, also
// for a file with no data rows.
struct StateActionPairs {
  std::vector<int32_t> states;
  std::vector<int32_t> actions;
};
absl::StatusOr<StateActionPairs> ReadStateActionPairs(std::istream& in,
                                                      std::string_view source_name);
absl::StatusOr<StateActionPairs> ReadStateActionPairs(const std::string& path);

// Writes `state,action,reward` and one row per pair, the reward in shortest
// round-trip form ("nan", "inf" or "-inf" when not finite): what `crirl
// reward eval --job J` prints for a finite job. InvalidArgument if `pairs`'
// states, actions and `rewards` differ in length.
absl::Status WriteEvaluatedPairs(const StateActionPairs& pairs, ConstVectorRef rewards,
                                 std::ostream& out);
absl::Status WriteEvaluatedPairs(const StateActionPairs& pairs, ConstVectorRef rewards,
                                 const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_CSV_H_
