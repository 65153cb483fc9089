#include "core/steps/reward_selection.h"

#include <chrono>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/steps/hessian_subspace.h"

namespace crirl {

std::string_view CriterionName(Criterion c) {
  switch (c) {
    case Criterion::kTraceHeuristic:
      return "tr-heu";
    case Criterion::kTraceOpt:
      return "tr-opt";
    case Criterion::kMaxEigenvalueOpt:
      return "me-opt";
    case Criterion::kTraceProjection:
      break;
  }
  return "tr-proj";
}

std::string_view ExtremeEigenvalueSolverName(ExtremeEigenvalueSolver s) {
  return s == ExtremeEigenvalueSolver::kDense ? "dense" : "lanczos";
}

namespace {

bool IsSdp(Criterion c) {
  return c == Criterion::kTraceOpt || c == Criterion::kMaxEigenvalueOpt;
}

SdpCriterion ToSdp(Criterion c) {
  return c == Criterion::kTraceOpt ? SdpCriterion::kTraceOpt : SdpCriterion::kMaxEigenvalueOpt;
}

}  // namespace

absl::StatusOr<Criterion> ParseCriterion(std::string_view name) {
  if (name == "tr-proj") return Criterion::kTraceProjection;
  if (name == "tr-heu") return Criterion::kTraceHeuristic;
  if (name == "tr-opt") return Criterion::kTraceOpt;
  if (name == "me-opt") return Criterion::kMaxEigenvalueOpt;
  return absl::InvalidArgumentError(
      absl::StrCat("selection.criterion: unknown criterion '", std::string(name),
                   "' (expected tr-proj, tr-heu, tr-opt or me-opt)"));
}

absl::Status SelectionOptions::Validate() const {
  if (!(definiteness_ratio >= 0.0 && definiteness_ratio <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "selection.definiteness_ratio: ", definiteness_ratio, " is outside [0, 1]"));
  }
  if (!(zero_tolerance >= 0.0 && zero_tolerance < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("selection.zero_tolerance: ",
                                                   zero_tolerance, " is outside [0, 1)"));
  }
  if (absl::Status st = lanczos.Validate(); !st.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("selection.", st.message()));
  }
  if (absl::Status st = sdp.Validate(); !st.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("selection.sdp: ", st.message()));
  }
  if (max_dense_sdp_doubles < 1) {
    return absl::InvalidArgumentError("selection.max_dense_sdp_doubles: must be >= 1");
  }
  if (!(subspace_tolerance > 0.0 && subspace_tolerance < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("selection.subspace_tolerance: ",
                                                   subspace_tolerance, " is outside (0, 1)"));
  }
  return absl::OkStatus();
}

absl::StatusOr<SelectionResult> SelectReward(ConstMatrixRef psi,
                                             const HessianEstimator& hessians,
                                             const SelectionOptions& options,
                                             const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  const Eigen::Index p = psi.cols();
  if (psi.rows() != hessians.num_pairs()) {
    return absl::InvalidArgumentError(absl::StrCat("psi: ", psi.rows(),
                                                   " rows, expected |D| = ",
                                                   hessians.num_pairs()));
  }
  if (p == 0) {
    return absl::FailedPreconditionError(
        "selection: the ECO-R space is empty (every reward over D moves the policy "
        "gradient); loosen eco_q.relative_tolerance or supply more demonstrations");
  }
  SelectionResult result;
  SelectionSummary& s = result.summary;
  s.criterion = options.criterion;
  s.definiteness_ratio = options.definiteness_ratio;
  s.num_features = static_cast<int32_t>(p);
  s.feature_traces = psi.transpose() * hessians.trace_functional();
  s.basis = options.criterion == Criterion::kTraceProjection
                ? "basis-free (R = -P_Psi t / ||P_Psi t||; weights = Psi^T R for the given Psi)"
                : "the given orthonormal ECO-R basis Psi (in SolveFinite: left singular "
                  "vectors of A Phi from Eigen::BDCSVD, decreasing singular values)";

  if (IsSdp(options.criterion)) {
    const int64_t k = hessians.num_params();
    if (static_cast<int64_t>(p) * k * k > options.max_dense_sdp_doubles) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "selection (", std::string(CriterionName(options.criterion)), "): ", p,
          " Hessians of ", k, " x ", k, " exceed max_dense_sdp_doubles = ",
          options.max_dense_sdp_doubles, "; use the reduced solver"));
    }
    std::vector<Matrix> basis_hessians(p);
    hessians.ForEachHessian(psi, [&](int32_t i, const Matrix& h) {
      basis_hessians[i] = h;
      return true;
    });
    CRIRL_ASSIGN_OR_RETURN(SdpResult sdp,
                           SolveSecondOrderSdp(basis_hessians, ToSdp(options.criterion),
                                               options.sdp, progress));
    s.basis = "the given orthonormal ECO-R basis Psi (the SDP optimum is basis-independent)";
    s.weights = sdp.weights;
    result.reward = psi * sdp.weights;
    result.reward /= result.reward.norm();
    s.sdp = sdp.summary;
  } else if (options.criterion == Criterion::kTraceProjection) {
    const double norm = s.feature_traces.norm();
    if (!(norm > 0.0)) {
      return absl::FailedPreconditionError(
          "selection (tr-proj): the Hessian trace vanishes on the whole ECO-R space");
    }
    s.weights = -s.feature_traces / norm;
    s.projected_trace_norm = norm;
    result.reward = psi * s.weights;
  } else {
    s.feature_max_eigenvalues.resize(p);
    s.feature_min_eigenvalues.resize(p);
    s.eigen_solver = options.eigen_solver;
    Vector signed_traces = Vector::Zero(p);
    Vector sign = Vector::Zero(p);
    const double r = options.definiteness_ratio;
    // Step 7's filter on lambda_min, lambda_max of H(psi_i) (4.18).
    auto classify = [&](Eigen::Index i, double lmin, double lmax) {
      s.feature_min_eigenvalues(i) = lmin;
      s.feature_max_eigenvalues(i) = lmax;
      const double zero = options.zero_tolerance * std::max(std::abs(lmin), std::abs(lmax));
      if (std::max(std::abs(lmin), std::abs(lmax)) == 0.0) return;  // dropped
      if (lmax <= -r * lmin + zero) {
        sign(i) = 1.0;
      } else if (lmin >= -r * lmax - zero) {
        sign(i) = -1.0;
      }
    };
    auto report = [&](Eigen::Index i) {
      return ReportProgress(progress, {"select", static_cast<double>(i) / p,
                                       absl::StrCat("eigenvalues ", i, " of ", p)});
    };
    Eigen::SelfAdjointEigenSolver<Matrix> eig;
    auto dense_extremes = [&](Eigen::Index i, const Matrix& h) {
      eig.compute(h, Eigen::EigenvaluesOnly);
      classify(i, eig.eigenvalues()(0), eig.eigenvalues()(eig.eigenvalues().size() - 1));
    };
    if (options.eigen_solver == ExtremeEigenvalueSolver::kDense) {
      absl::Status cancelled;
      const bool finished = hessians.ForEachHessian(psi, [&](int32_t i, const Matrix& h) {
        if (i % 16 == 0) {
          cancelled = report(i);
          if (!cancelled.ok()) return false;
        }
        dense_extremes(i, h);
        return true;
      });
      if (!finished) return cancelled;
    } else {
      // H(psi_i) = sum_e (h^T psi_i)_e M_e: the Lanczos runs see each
      // Hessian only through products, 16 features per batch of prepared
      // operators (the cancellation check of the dense loop kept per batch).
      // N x p, in blocks of columns with a poll between them (0.7 s of CPU
      // in one product for 8000 Taxi episodes x 1514 features).
      CRIRL_ASSIGN_OR_RETURN(const Matrix coeffs,
                             hessians.HTransposeTimes(psi, 128, [&] { return report(0); }));
      const int32_t k = hessians.num_params();
      std::mt19937_64 rng(options.lanczos_seed);
      std::normal_distribution<double> normal;
      Vector start(k);
      constexpr Eigen::Index kBatch = 16;
      for (Eigen::Index i0 = 0; k > 0 && i0 < p; i0 += kBatch) {
        CRIRL_RETURN_IF_ERROR(report(i0));
        const Eigen::Index nb = std::min(kBatch, p - i0);
        HessianEstimator::Products products = hessians.MakeProducts(coeffs.middleCols(i0, nb));
        for (Eigen::Index b = 0; b < nb; ++b) {
          for (int32_t j = 0; j < k; ++j) start(j) = normal(rng);
          const ExtremeEigenvalues ev = LanczosExtremeEigenvalues(
              k,
              [&](ConstVectorRef v, Eigen::Ref<Vector> out) {
                products.Apply(static_cast<int32_t>(b), v, out);
              },
              start, options.lanczos);
          s.lanczos_products += ev.iterations;
          if (ev.converged) {
            classify(i0 + b, ev.min, ev.max);
          } else {
            ++s.dense_eigen_fallbacks;
            dense_extremes(i0 + b, hessians.Combine(coeffs.col(i0 + b)));
          }
        }
      }
    }
    for (Eigen::Index i = 0; i < p; ++i) {
      if (sign(i) > 0) ++s.kept;
      if (sign(i) < 0) ++s.flipped;
      signed_traces(i) = sign(i) * s.feature_traces(i);
    }
    s.dropped = static_cast<int32_t>(p) - s.kept - s.flipped;
    const double norm = signed_traces.norm();
    if (s.kept + s.flipped == 0 || !(norm > 0.0)) {
      return absl::FailedPreconditionError(absl::StrCat(
          "selection (tr-heu): the definiteness filter kept none of the ", p,
          " ECO-R features (definiteness_ratio ", r,
          "); raise selection.definiteness_ratio or use criterion tr-proj"));
    }
    // omega on the (possibly flipped) features, mapped back to the basis.
    s.weights = -(sign.array() * signed_traces.array()).matrix() / norm;
    result.reward = psi * s.weights;
  }
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

absl::StatusOr<SelectionResult> SelectRewardReduced(const EcoRProjector& projector,
                                                    const HessianEstimator& hessians,
                                                    const SelectionOptions& options,
                                                    const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (projector.num_pairs() != hessians.num_pairs()) {
    return absl::InvalidArgumentError(absl::StrCat("projector: ", projector.num_pairs(),
                                                   " rows, expected |D| = ",
                                                   hessians.num_pairs()));
  }
  if (options.criterion == Criterion::kTraceHeuristic) {
    return absl::InvalidArgumentError(
        "selection.criterion: tr-heu filters individual ECO-R basis vectors and runs on the "
        "dense path only (solver dense or auto)");
  }
  if (projector.dimension() == 0) {
    return absl::FailedPreconditionError(
        "selection: the ECO-R space is empty (every reward over D moves the policy "
        "gradient); loosen eco_q.relative_tolerance or supply more demonstrations");
  }
  if (absl::Status st = ReportProgress(progress, {"select", 0.0, "projecting"}); !st.ok())
    return st;
  SelectionResult result;
  SelectionSummary& s = result.summary;
  s.criterion = options.criterion;
  s.num_features = projector.dimension();
  s.path = "reduced";
  if (IsSdp(options.criterion)) {
    HessianSubspaceOptions subspace_options;
    subspace_options.relative_tolerance = options.subspace_tolerance;
    CRIRL_ASSIGN_OR_RETURN(HessianSubspace sub, ComputeHessianSubspace(projector, hessians,
                                                                       subspace_options,
                                                                       progress));
    s.subspace_dimension = sub.dimension();
    if (sub.dimension() == 0) {
      return absl::FailedPreconditionError(
          "selection: the Hessian-relevant subspace is empty (every ECO-R has a zero Hessian)");
    }
    if (absl::Status st = ReportProgress(progress, {"select", 0.2, "semidefinite program"});
        !st.ok())
      return st;
    CRIRL_ASSIGN_OR_RETURN(SdpResult sdp, SolveSecondOrderSdp(sub.hessians,
                                                              ToSdp(options.criterion),
                                                              options.sdp, progress));
    s.basis = "orthonormal basis of the Hessian-relevant subspace S (basis-independent optimum)";
    s.weights = sdp.weights;
    result.reward = SubspaceReward(projector, hessians, sub, sdp.weights);
    result.reward /= result.reward.norm();
    s.sdp = sdp.summary;
    s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
  }
  s.basis = "basis-free (R = -P_Psi t / ||P_Psi t||, P_Psi through its complement)";
  const Vector pt = projector.Apply(hessians.trace_functional());
  const double norm = pt.norm();
  if (!(norm > 0.0)) {
    return absl::FailedPreconditionError(
        "selection (tr-proj): the Hessian trace vanishes on the whole ECO-R space");
  }
  result.reward = -pt / norm;
  s.projected_trace_norm = norm;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace crirl
