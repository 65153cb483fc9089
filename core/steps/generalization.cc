#include "core/steps/generalization.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/enum_names.h"

namespace crirl {
namespace {

constexpr EnumName<Generalization> kGeneralizationNames[] = {
    {Generalization::kNone, "none"},
    {Generalization::kQBasis, "q-basis"},
    {Generalization::kRewardBasis, "reward-basis"},
    {Generalization::kScaledExtension, "scaled-knn"},
    {Generalization::kQBasisScaled, "q-basis-scaled"},
    {Generalization::kRewardBasisScaled, "reward-basis-scaled"},
};

}  // namespace

std::string_view GeneralizationName(Generalization g) {
  return NameIn(kGeneralizationNames, g, "none");
}

absl::StatusOr<Generalization> ParseGeneralization(std::string_view name) {
  return ParseIn(kGeneralizationNames, name, "generalize: unknown ", '"');
}

Generalization BasisOf(Generalization g) {
  switch (g) {
    case Generalization::kQBasis:
    case Generalization::kQBasisScaled:
      return Generalization::kQBasis;
    case Generalization::kRewardBasis:
    case Generalization::kRewardBasisScaled:
      return Generalization::kRewardBasis;
    default:
      return Generalization::kNone;
  }
}

bool ScalesExtension(Generalization g) {
  return g == Generalization::kScaledExtension || g == Generalization::kQBasisScaled ||
         g == Generalization::kRewardBasisScaled;
}

absl::Status GeneralizeOptions::Validate() const {
  if (basis_size < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("generalize.basis_size: ", basis_size, " must be >= 1"));
  }
  if (!(basis_width >= 0.0) || !std::isfinite(basis_width)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "generalize.basis_width: ", basis_width, " must be finite and >= 0 (0 = automatic)"));
  }
  return absl::OkStatus();
}

absl::Status HoldoutOptions::Validate() const {
  if (folds != 0 && folds < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("holdout.folds: ", folds, " must be 0 (off) or >= 2"));
  }
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) {
    return absl::InvalidArgumentError(
        absl::StrCat("holdout.tolerance: ", tolerance, " must be finite and > 0"));
  }
  return absl::OkStatus();
}

void FinishHoldoutDiagnostic(ConstMatrixRef heldout_hessian, ConstVectorRef theta,
                             double relative_tolerance, HoldoutDiagnostic* d) {
  d->tolerance = relative_tolerance * std::max(1.0, theta.norm());
  const Matrix sym = 0.5 * (heldout_hessian + heldout_hessian.transpose());
  Eigen::SelfAdjointEigenSolver<Matrix> eig(sym);
  d->heldout_negative_definite = sym.size() > 0 && eig.eigenvalues().maxCoeff() < 0.0;
  d->heldout_step = Vector();
  d->heldout_step_norm = std::numeric_limits<double>::infinity();
  if (d->heldout_negative_definite) {
    // -H^{-1} g through the eigenbasis (H symmetric negative definite).
    const Matrix& v = eig.eigenvectors();
    d->heldout_step =
        -(v * (v.transpose() * d->heldout_gradient).cwiseQuotient(eig.eigenvalues()));
    d->heldout_step_norm = d->heldout_step.norm();
  }
  d->optimum_at_expert = d->heldout_negative_definite && d->heldout_step_norm <= d->tolerance;
  if (d->optimum_at_expert) {
    d->verdict = absl::StrFormat(
        "the reward's optimum is at the expert's policy on held-out data (%d folds: held-out "
        "Hessian negative definite, Newton step %.3g <= %.3g)",
        d->folds, d->heldout_step_norm, d->tolerance);
  } else if (!d->heldout_negative_definite) {
    d->verdict = absl::StrFormat(
        "the reward's optimum is not at the expert's policy on held-out data (%d folds: the "
        "held-out Hessian is not negative definite, largest eigenvalue %.3g)",
        d->folds, eig.eigenvalues().size() > 0 ? eig.eigenvalues().maxCoeff() : 0.0);
  } else {
    d->verdict = absl::StrFormat(
        "the reward's optimum is not at the expert's policy on held-out data (%d folds: "
        "held-out Newton step %.3g > %.3g)",
        d->folds, d->heldout_step_norm, d->tolerance);
  }
}

absl::StatusOr<Matrix> RbfFeatures(ConstMatrixRef z, const GeneralizeOptions& options,
                                   double* width_used) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  const Eigen::Index n = z.rows();
  if (n < 1 || z.cols() < 1) {
    return absl::InvalidArgumentError("generalize: no samples to place the reward basis on");
  }
  const Eigen::Index m = std::min<Eigen::Index>(options.basis_size, n);
  // Farthest-point sampling: start at the sample nearest the mean, then
  // repeatedly add the sample farthest from the chosen centres.
  std::vector<Eigen::Index> centres;
  centres.reserve(static_cast<size_t>(m));
  const Eigen::RowVectorXd mean = z.colwise().mean();
  Eigen::Index first = 0;
  (z.rowwise() - mean).rowwise().squaredNorm().minCoeff(&first);
  centres.push_back(first);
  Vector nearest = (z.rowwise() - z.row(first)).rowwise().squaredNorm();
  while (static_cast<Eigen::Index>(centres.size()) < m) {
    Eigen::Index next = 0;
    const double far = nearest.maxCoeff(&next);
    if (!(far > 0.0)) break;  // every remaining sample coincides with a centre
    centres.push_back(next);
    nearest = nearest.cwiseMin((z.rowwise() - z.row(next)).rowwise().squaredNorm());
  }
  const Eigen::Index mc = static_cast<Eigen::Index>(centres.size());
  Matrix c(mc, z.cols());
  for (Eigen::Index i = 0; i < mc; ++i) c.row(i) = z.row(centres[static_cast<size_t>(i)]);
  double h = options.basis_width;
  if (!(h > 0.0)) {
    std::vector<double> gaps;
    for (Eigen::Index i = 0; i < mc; ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (Eigen::Index j = 0; j < mc; ++j) {
        if (j != i) best = std::min(best, (c.row(i) - c.row(j)).squaredNorm());
      }
      if (std::isfinite(best)) gaps.push_back(std::sqrt(best));
    }
    if (!gaps.empty()) {
      std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
      h = gaps[gaps.size() / 2];
    }
    if (!(h > 0.0)) h = 1.0;
  }
  *width_used = h;
  Matrix b(n, mc);
  const double inv = 1.0 / (2.0 * h * h);
  for (Eigen::Index i = 0; i < mc; ++i) {
    b.col(i) = (-(z.rowwise() - c.row(i)).rowwise().squaredNorm() * inv).array().exp().matrix();
  }
  return b;
}

Matrix NullSpace(ConstMatrixRef c, int32_t* rank) {
  const Eigen::Index m = c.cols();
  if (c.rows() == 0 || c.norm() == 0.0) {
    if (rank != nullptr) *rank = 0;
    return Matrix::Identity(m, m);
  }
  Eigen::JacobiSVD<Matrix> svd(c, Eigen::ComputeFullV);
  const Vector& s = svd.singularValues();
  int32_t r = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) r += s(i) > 1e-10 * s(0) ? 1 : 0;
  if (rank != nullptr) *rank = r;
  return svd.matrixV().rightCols(m - r);
}

Matrix OrthonormalSpan(ConstMatrixRef a) {
  if (a.cols() == 0 || a.norm() == 0.0) return Matrix(a.rows(), 0);
  Eigen::BDCSVD<Matrix> svd(a, Eigen::ComputeThinU);
  const Vector& s = svd.singularValues();
  Eigen::Index r = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) r += s(i) > 1e-10 * s(0) ? 1 : 0;
  return svd.matrixU().leftCols(r);
}

Matrix ScoreToGoGradient(ConstMatrixRef scores, const std::vector<int64_t>& episode_lengths,
                         double gamma, ConstMatrixRef features) {
  const Eigen::Index d = scores.cols(), m = features.cols();
  int64_t longest = 0;
  for (int64_t len : episode_lengths) longest = std::max(longest, len);
  // b_t: the mean feature row over the episodes that reach step t.
  Matrix baseline = Matrix::Zero(longest, m);
  std::vector<double> reach(static_cast<size_t>(longest), 0.0);
  {
    Eigen::Index row = 0;
    for (int64_t len : episode_lengths) {
      for (int64_t t = 0; t < len; ++t, ++row) {
        baseline.row(t) += features.row(row);
        reach[static_cast<size_t>(t)] += 1.0;
      }
    }
  }
  for (int64_t t = 0; t < longest; ++t) baseline.row(t) /= reach[static_cast<size_t>(t)];
  Matrix g = Matrix::Zero(d, m);
  Eigen::Index row = 0;
  Vector cumulative(d);
  for (int64_t len : episode_lengths) {
    cumulative.setZero();
    double discount = 1.0;
    for (int64_t t = 0; t < len; ++t, ++row) {
      cumulative += scores.row(row).transpose();
      g += (discount * cumulative) * (features.row(row) - baseline.row(t));
      discount *= gamma;
    }
  }
  return g / static_cast<double>(std::max<size_t>(episode_lengths.size(), 1));
}

}  // namespace crirl
