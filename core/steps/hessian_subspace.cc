#include "core/steps/hessian_subspace.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>

#include "absl/strings/str_cat.h"
#include "core/base/abandonable_call.h"
#include "core/base/status_macros.h"

namespace crirl {
namespace {

// Columns per block of the O(min(N, |D|)^2 q) products below: the cancel is
// polled between blocks.
constexpr Eigen::Index kGramBlock = 256;

// The Gram matrix of P h on `side` (header comment), formed on the caller's
// thread block by block.
absl::StatusOr<Matrix> GramMatrix(const EcoRProjector& projector, const HessianEstimator& hessians,
                                  SubspaceSide side,
                                  const std::function<absl::Status()>& poll) {
  const SparseMatrix& gamma = hessians.discounted_visits();
  const Vector& m = hessians.mean_visits();
  const double n_ep = static_cast<double>(hessians.num_episodes());
  auto polled = [&poll] { return poll ? poll() : absl::OkStatus(); };
  Matrix gram;
  if (side == SubspaceSide::kEpisodes) {
    // K = h^T h - (Q^T h)^T (Q^T h), h = (Gamma - m 1^T) / N.
    gram = Matrix(SparseMatrix(gamma.transpose() * gamma));
    const Vector gtm = gamma.transpose() * m;
    gram.colwise() -= gtm;
    gram.rowwise() -= gtm.transpose();
    gram.array() += m.squaredNorm();
    gram /= n_ep * n_ep;
    Matrix qth = projector.ComplementTransposeTimes(gamma);  // q x N
    qth.colwise() -= projector.ComplementTransposeTimes(m).col(0);
    qth /= n_ep;
    for (Eigen::Index b = 0; b < gram.cols(); b += kGramBlock) {
      CRIRL_RETURN_IF_ERROR(polled());
      const Eigen::Index w = std::min(kGramBlock, gram.cols() - b);
      gram.middleCols(b, w).noalias() -= qth.transpose() * qth.middleCols(b, w);
    }
  } else {
    // C = P X P with X = h h^T = (Gamma Gamma^T - g m^T - m g^T + N m m^T) / N^2,
    // g = Gamma 1; P applied to blocks of columns, P X P = P (P X)^T.
    Matrix x = Matrix(SparseMatrix(gamma * gamma.transpose()));
    const Vector g = gamma * Vector::Ones(gamma.cols());
    x.noalias() -= g * m.transpose();
    x.noalias() -= m * g.transpose();
    x.noalias() += n_ep * (m * m.transpose());
    x /= n_ep * n_ep;
    for (int pass = 0; pass < 2; ++pass) {
      for (Eigen::Index b = 0; b < x.cols(); b += kGramBlock) {
        CRIRL_RETURN_IF_ERROR(polled());
        const Eigen::Index w = std::min(kGramBlock, x.cols() - b);
        x.middleCols(b, w) = projector.Apply(x.middleCols(b, w));
      }
      x.transposeInPlace();
    }
    gram = std::move(x);
  }
  gram = 0.5 * (gram + gram.transpose());
  return gram;
}

// The eigendecomposition of the Gram matrix, owned jointly by the caller and
// the thread that runs it (RunAbandonable): after a cancel that thread may
// outlive the call and frees the matrices when it ends.
struct GramEigen {
  Matrix gram;  // input, freed once decomposed
  double relative_tolerance = 0.0;
  std::function<void()> before;  // test seam
  Vector eigenvalues;            // all, decreasing
  Matrix vectors;                // the leading dim eigenvectors, same order

  absl::Status Run() {
    if (before) before();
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
    vectors = eig.eigenvectors().rightCols(dim).rowwise().reverse();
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
  const int32_t size =
      side == SubspaceSide::kPairs ? hessians.num_pairs() : hessians.num_episodes();
  auto poll_with = [&progress](std::string what) -> std::function<absl::Status()> {
    if (!progress) return {};
    return [&progress, what = std::move(what)] {
      return ReportProgress(progress, {"select", 0.02, what});
    };
  };
  auto eig = std::make_shared<GramEigen>();
  eig->relative_tolerance = relative_tolerance;
  if (progress) eig->before = options.before_eigendecomposition;
  CRIRL_ASSIGN_OR_RETURN(
      eig->gram,
      GramMatrix(projector, hessians, side,
                 poll_with(absl::StrCat("Hessian-relevant subspace: ", size,
                                        "-square Gram matrix"))));
  CRIRL_RETURN_IF_ERROR(RunAbandonable(
      [eig] { return eig->Run(); },
      poll_with(absl::StrCat("Hessian-relevant subspace: eigendecomposition of the ", size,
                             "-square Gram matrix"))));

  HessianSubspace out;
  out.relative_tolerance = relative_tolerance;
  out.side = side;
  out.gram_eigenvalues = std::move(eig->eigenvalues);
  const Matrix& vectors = eig->vectors;
  const Eigen::Index dim = vectors.cols();
  const Vector lambda = out.gram_eigenvalues.head(dim);
  Matrix combine;  // N x dim: H(s_i) = sum_e combine(e, i) M_e
  if (side == SubspaceSide::kEpisodes) {
    out.coefficients = vectors * lambda.cwiseSqrt().cwiseInverse().asDiagonal();
    combine = vectors * lambda.cwiseSqrt().asDiagonal();
  } else {
    // h^T U (N x dim), in polled blocks of columns (0.9 s of CPU in one
    // product for 8000 Taxi episodes x 1511 basis vectors).
    CRIRL_ASSIGN_OR_RETURN(
        combine, hessians.HTransposeTimes(vectors, kGramBlock, [&] {
          return ReportProgress(
              progress, {"select", 0.05, "Hessian-relevant subspace: basis coefficients"});
        }));
    out.coefficients = combine * lambda.cwiseInverse().asDiagonal();
  }
  out.hessians.reserve(dim);
  for (Eigen::Index i = 0; i < dim; ++i) {
    // One Hessian is O(|S| k^2) (structured) or O(N k^2); poll between them.
    if (progress && i % 8 == 0) {
      CRIRL_RETURN_IF_ERROR(ReportProgress(
          progress, {"select", 0.05 + 0.1 * static_cast<double>(i) / dim,
                     absl::StrCat("Hessian-relevant subspace: Hessian ", i, " of ", dim)}));
    }
    out.hessians.push_back(hessians.Combine(combine.col(i)));
  }
  return out;
}

Vector SubspaceReward(const EcoRProjector& projector, const HessianEstimator& hessians,
                      const HessianSubspace& subspace, ConstVectorRef weights) {
  const Vector c = subspace.coefficients * weights;
  return projector.Apply(hessians.HTimes(c));
}

}  // namespace crirl
