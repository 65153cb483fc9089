// Readers of the curves crirl writes, on the one CSV lexer (csv_lexer.h,
// the rules of csv.h), for `crirl plot curves`:
//   `crirl eval`'s DIR/curves.csv: header
//     iteration,<m>_mean,<m>_ci_low,<m>_ci_high,...  (one triple per metric)
//   then one row per recorded iteration;
//   `crirl experiment`'s figure DIR/<id>.csv: header
//     series,x,mean,ci_low,ci_high
//   then one row per point, the series label double-quoted (it may hold
//   commas; it holds no '"'), a series' rows in x order.
#ifndef CRIRL_CORE_FORMATS_CURVES_CSV_H_
#define CRIRL_CORE_FORMATS_CURVES_CSV_H_

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace crirl::formats {

struct Curve {
  std::vector<double> x, mean;
  // Empty when the file has no <m>_ci_low / <m>_ci_high columns.
  std::vector<double> lower, upper;
};

// One named series of a file.
struct NamedCurve {
  std::string name;
  Curve curve;
};

// The metrics a curves header names (the <m> of every <m>_mean column).
std::vector<std::string> CurveMetrics(const std::vector<std::string>& header);

// `metric`'s curve. InvalidArgument "<path>:<line>:<column> (<name>):
// <what>" for a bad header (first column not `iteration`, no <metric>_mean:
// the message lists the metrics the file has), a row with another field
// count, or a value that is not a finite number; "<path>: no data rows ..."
// for a file without rows; NotFound when it cannot be opened.
absl::StatusOr<Curve> ReadEvalCurve(const std::string& path, std::string_view metric);

// True when the file's header is an experiment figure's (first field
// `series`); NotFound / InvalidArgument as the readers when it has none.
absl::StatusOr<bool> IsExperimentFigureCsv(const std::string& path);

// Every series of an experiment figure CSV, in order of first appearance.
// InvalidArgument "<path>:<line>:<column> (<name>): <what>" for another
// header, an unterminated quote, a row with another field count, or a
// value that is not a finite number; "<path>: no data rows ..." without
// rows.
absl::StatusOr<std::vector<NamedCurve>> ReadExperimentFigure(const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_CURVES_CSV_H_
