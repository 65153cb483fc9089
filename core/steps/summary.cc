#include "core/steps/summary.h"

#include "core/base/enum_names.h"

namespace crirl {

constexpr EnumName<SolverPath> kSolverPaths[] = {
    {SolverPath::kAuto, "auto"}, {SolverPath::kReduced, "reduced"}, {SolverPath::kDense, "dense"}};

std::string_view SolverPathName(SolverPath path) { return NameIn(kSolverPaths, path, "auto"); }

absl::StatusOr<SolverPath> ParseSolverPath(std::string_view name) {
  return ParseIn(kSolverPaths, name, "solver: unknown solver path ", '\'');
}

SolverPath ResolveSolverPath(SolverPath requested, Criterion criterion) {
  if (requested != SolverPath::kAuto) return requested;
  return criterion == Criterion::kTraceHeuristic ? SolverPath::kDense : SolverPath::kReduced;
}

}  // namespace crirl
