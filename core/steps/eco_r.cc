#include "core/steps/eco_r.h"

#include <chrono>
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <memory>

#include <Eigen/SVD>

#include "absl/strings/str_cat.h"
#include "core/base/abandonable_call.h"
#include "core/base/enum_names.h"
#include "core/base/status_macros.h"
#include "core/steps/episode_transitions.h"

namespace crirl {

constexpr EnumName<EcoRMode> kEcoRModes[] = {{EcoRMode::kModelFree, "model-free"},
                                             {EcoRMode::kModelBased, "model-based"}};

std::string_view EcoRModeName(EcoRMode mode) { return NameIn(kEcoRModes, mode, "model-free"); }

absl::StatusOr<EcoRMode> ParseEcoRMode(std::string_view name) {
  return ParseIn(kEcoRModes, name, "eco_r.mode: unknown mode ", '\'');
}

absl::Status EcoROptions::Validate() const {
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "eco_r.relative_tolerance: ", relative_tolerance, " is outside (0, 1)"));
  }
  return absl::OkStatus();
}

SparseMatrix ModelFreeShapingOperator(const VisitedPairs& pairs, ConstMatrixRef pi) {
  std::vector<Eigen::Triplet<double>> t;
  for (int32_t s : pairs.states()) {
    const auto& js = pairs.PairsOfState(s);
    for (int32_t j : js) {
      t.emplace_back(j, j, 1.0);
      for (int32_t jp : js) t.emplace_back(j, jp, -pi(s, pairs.action(jp)));
    }
  }
  SparseMatrix op(pairs.size(), pairs.size());
  op.setFromTriplets(t.begin(), t.end());
  return op;
}

SparseMatrix ModelBasedBellmanOperator(const VisitedPairs& pairs,
                                       const FiniteDataset& dataset, ConstMatrixRef pi,
                                       int32_t* rows_without_transitions) {
  const int32_t n = pairs.size();
  // Successor counts per pair; -1 stands for the absorbing state.
  std::vector<std::map<int32_t, double>> next(n);
  std::vector<double> total(n, 0.0);
  ForEachTransition(dataset, [&](size_t, size_t, const Step& step, int32_t successor) {
    if (successor == kUnknownSuccessor) return;
    const int32_t j = pairs.Find(step.state, step.action);
    // kAbsorbedSuccessor: mass to the absorbing state, whose value is zero.
    if (successor != kAbsorbedSuccessor) next[j][successor] += 1.0;
    total[j] += 1.0;
  });
  std::vector<Eigen::Triplet<double>> trip;
  int32_t missing = 0;
  for (int32_t j = 0; j < n; ++j) {
    trip.emplace_back(j, j, 1.0);
    if (total[j] == 0.0) {
      ++missing;
      continue;
    }
    for (const auto& [sp, count] : next[j]) {
      const double p = count / total[j];
      for (int32_t jp : pairs.PairsOfState(sp)) {
        trip.emplace_back(j, jp, -dataset.gamma * p * pi(sp, pairs.action(jp)));
      }
    }
  }
  if (rows_without_transitions != nullptr) *rows_without_transitions = missing;
  SparseMatrix op(n, n);
  op.setFromTriplets(trip.begin(), trip.end());
  return op;
}

absl::StatusOr<EcoRResult> ComputeEcoR(const SparseMatrix& op, ConstMatrixRef phi,
                                       const EcoROptions& options,
                                       const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (op.rows() != phi.rows() || op.cols() != phi.rows()) {
    return absl::InvalidArgumentError(absl::StrCat("eco_r: operator is ", op.rows(), " x ",
                                                   op.cols(), " but Phi has ", phi.rows(),
                                                   " rows"));
  }
  EcoRResult result;
  EcoRSummary& s = result.summary;
  s.mode = options.mode;
  s.input_dimension = static_cast<int32_t>(phi.cols());
  s.relative_tolerance = options.relative_tolerance;
  if (phi.cols() == 0) {
    result.psi = Matrix(phi.rows(), 0);
    return result;
  }
  // The SVD's input and outputs, shared with the thread that computes it
  // (which may outlive a cancelled call and then frees them).
  struct Svd {
    Matrix raw;
    Vector sv;
    Matrix u;
  };
  auto svd = std::make_shared<Svd>();
  svd->raw = op * phi;
  std::function<absl::Status()> poll;
  if (progress) poll = [&progress] { return ReportProgress(progress, {"eco_r", 0.35, "SVD of A Phi"}); };
  CRIRL_RETURN_IF_ERROR(RunAbandonable(
      [svd] {
        Eigen::BDCSVD<Matrix> f(svd->raw, Eigen::ComputeThinU);
        svd->sv = f.singularValues();
        svd->u = f.matrixU();
        svd->raw.resize(0, 0);
        return absl::OkStatus();
      },
      poll));
  const Vector& sv = svd->sv;
  // Relative to the larger of sigma_max and ||A||_1: when A annihilates all
  // of Phi (e.g. tabular ECO-Q that are constant on fully visited states),
  // every singular value is round-off and a purely relative rule would keep
  // them. ||A Phi||_2 <= ||A||_2 <= sqrt(|D|) ||A||_1 for orthonormal Phi.
  double op_norm1 = 0.0;
  for (int k = 0; k < op.outerSize(); ++k) {
    double col = 0.0;
    for (SparseMatrix::InnerIterator it(op, k); it; ++it) col += std::abs(it.value());
    op_norm1 = std::max(op_norm1, col);
  }
  const double threshold =
      options.relative_tolerance * std::max(sv.size() ? sv(0) : 0.0, op_norm1);
  int32_t p = 0;
  while (p < sv.size() && sv(p) > threshold && sv(p) > 0.0) ++p;
  result.psi = svd->u.leftCols(p);
  s.dimension = p;
  s.absolute_threshold = threshold;
  s.singular_values = sv;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace crirl
