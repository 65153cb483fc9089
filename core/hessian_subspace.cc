#include "core/hessian_subspace.h"

#include <cmath>
#include <memory>
#include <utility>

#include <Eigen/Eigenvalues>

#include "absl/strings/str_cat.h"
#include "core/abandonable_call.h"
#include "core/status_macros.h"

namespace crirl {
namespace {

// Everything the Gram step reads and writes, owned jointly by the caller and
// the thread that runs it (RunAbandonable): after a cancel that thread may
// outlive the call and frees all of it when it ends.
struct GramStep {
  // Inputs (copies: the caller's projector and estimator may be gone).
  EcoRProjector projector;
  SparseMatrix gamma;  // Gamma, |D| x N
  Vector mean_visits;  // m
  SubspaceSide side = SubspaceSide::kEpisodes;
  double relative_tolerance = 0.0;
  std::function<void()> before;  // test seam
  // Outputs.
  Vector eigenvalues;  // decreasing
  Matrix coefficients;  // N x dim: s_i = P h coefficients.col(i)
  Matrix combine;       // N x dim: H(s_i) = sum_e combine(e, i) M_e

  explicit GramStep(EcoRProjector p) : projector(std::move(p)) {}

  absl::Status Run() {
    if (before) before();
    const double n_ep = static_cast<double>(gamma.cols());
    const Vector& m = mean_visits;
    Matrix gram;
    if (side == SubspaceSide::kEpisodes) {
      // K = h^T h - (Q^T h)^T (Q^T h), h = (Gamma - m 1^T) / N.
      const Matrix gtg = Matrix(SparseMatrix(gamma.transpose() * gamma));
      const Vector gtm = gamma.transpose() * m;
      gram = gtg;
      gram.colwise() -= gtm;
      gram.rowwise() -= gtm.transpose();
      gram.array() += m.squaredNorm();
      gram /= n_ep * n_ep;
      Matrix qth = projector.ComplementTransposeTimes(gamma);  // q x N
      qth.colwise() -= projector.ComplementTransposeTimes(m).col(0);
      qth /= n_ep;
      gram.noalias() -= qth.transpose() * qth;
    } else {
      // C = P X P with X = h h^T = (Gamma Gamma^T - g m^T - m g^T + N m m^T) / N^2,
      // g = Gamma 1.
      Matrix x = Matrix(SparseMatrix(gamma * gamma.transpose()));
      const Vector g = gamma * Vector::Ones(gamma.cols());
      x.noalias() -= g * m.transpose();
      x.noalias() -= m * g.transpose();
      x.noalias() += n_ep * (m * m.transpose());
      x /= n_ep * n_ep;
      const Matrix px = projector.Apply(x);
      gram = projector.Apply(px.transpose());
    }
    gram = 0.5 * (gram + gram.transpose());
    Eigen::SelfAdjointEigenSolver<Matrix> eig(gram);
    if (eig.info() != Eigen::Success) {
      return absl::InternalError("subspace: eigendecomposition of the Gram matrix failed");
    }
    gram.resize(0, 0);
    const Eigen::Index n = eig.eigenvalues().size();
    eigenvalues = eig.eigenvalues().reverse();
    const double lmax = n > 0 ? eigenvalues(0) : 0.0;
    Eigen::Index dim = 0;
    while (dim < n && eigenvalues(dim) > relative_tolerance * lmax && eigenvalues(dim) > 0.0)
      ++dim;
    // Leading eigenvectors, in decreasing order of their eigenvalues.
    const Matrix vectors = eig.eigenvectors().rightCols(dim).rowwise().reverse();
    const Vector lambda = eigenvalues.head(dim);
    if (side == SubspaceSide::kEpisodes) {
      coefficients = vectors * lambda.cwiseSqrt().cwiseInverse().asDiagonal();
      combine = vectors * lambda.cwiseSqrt().asDiagonal();
    } else {
      // h^T U = (Gamma^T U - 1 (m^T U)) / N.
      combine = gamma.transpose() * vectors;
      combine.rowwise() -= m.transpose() * vectors;
      combine /= n_ep;
      coefficients = combine * lambda.cwiseInverse().asDiagonal();
    }
    return absl::OkStatus();
  }
};

}  // namespace

absl::StatusOr<HessianSubspace> ComputeHessianSubspace(const EcoRProjector& projector,
                                                       const HessianEstimator& hessians,
                                                       const HessianSubspaceOptions& options,
                                                       const ProgressCallback& progress) {
  const double relative_tolerance = options.relative_tolerance;
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "selection.subspace_tolerance: ", relative_tolerance, " is outside (0, 1)"));
  }
  if (projector.num_pairs() != hessians.num_pairs()) {
    return absl::InvalidArgumentError(absl::StrCat("subspace: projector over ",
                                                   projector.num_pairs(),
                                                   " pairs, Hessian terms over ",
                                                   hessians.num_pairs()));
  }
  SubspaceSide side = options.side;
  if (side == SubspaceSide::kAuto) {
    side = hessians.num_pairs() < hessians.num_episodes() ? SubspaceSide::kPairs
                                                           : SubspaceSide::kEpisodes;
  }
  auto step = std::make_shared<GramStep>(projector);
  step->gamma = hessians.discounted_visits();
  step->mean_visits = hessians.mean_visits();
  step->side = side;
  step->relative_tolerance = relative_tolerance;
  if (progress) step->before = options.before_eigendecomposition;
  const std::string what =
      absl::StrCat("Hessian-relevant subspace: eigendecomposition of the ",
                   side == SubspaceSide::kPairs ? hessians.num_pairs() : hessians.num_episodes(),
                   "-square Gram matrix");
  std::function<absl::Status()> poll;
  if (progress) poll = [&] { return ReportProgress(progress, {"select", 0.02, what}); };
  CRIRL_RETURN_IF_ERROR(RunAbandonable([step] { return step->Run(); }, poll));

  HessianSubspace out;
  out.relative_tolerance = relative_tolerance;
  out.side = side;
  out.gram_eigenvalues = std::move(step->eigenvalues);
  out.coefficients = std::move(step->coefficients);
  const Eigen::Index dim = out.coefficients.cols();
  out.hessians.reserve(dim);
  for (Eigen::Index i = 0; i < dim; ++i) {
    // One Hessian is O(|S| k^2) (structured) or O(N k^2); poll between them.
    if (progress && i % 8 == 0) {
      CRIRL_RETURN_IF_ERROR(ReportProgress(
          progress, {"select", 0.05 + 0.1 * static_cast<double>(i) / dim,
                     absl::StrCat("Hessian-relevant subspace: Hessian ", i, " of ", dim)}));
    }
    out.hessians.push_back(hessians.Combine(step->combine.col(i)));
  }
  return out;
}

Vector SubspaceReward(const EcoRProjector& projector, const HessianEstimator& hessians,
                      const HessianSubspace& subspace, ConstVectorRef weights) {
  const Vector c = subspace.coefficients * weights;
  return projector.Apply(hessians.HTimes(c));
}

}  // namespace crirl
