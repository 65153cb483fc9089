#include "core/eco_r_projector.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <Eigen/SparseLU>
#include <Eigen/UmfPackSupport>

#include "absl/strings/str_cat.h"
#include "core/abandonable_call.h"
#include "core/status_macros.h"

namespace crirl {
namespace {

using RowSparse = Eigen::SparseMatrix<double, Eigen::RowMajor>;
using EigenLu = Eigen::SparseLU<SparseMatrix, Eigen::COLAMDOrdering<int>>;
using UmfpackLu = Eigen::UmfPackLU<SparseMatrix>;

std::string LuError(const EigenLu& lu) { return lu.lastErrorMessage(); }
std::string LuError(const UmfpackLu&) { return "UMFPACK reported a singular or invalid matrix"; }

// Strongly connected components of the graph with an edge i -> j for every
// stored non-zero T(i, j), i != j (iterative Tarjan; component ids are in
// reverse topological order, which we do not rely on).
std::vector<int32_t> StronglyConnectedComponents(const RowSparse& t, int32_t* num_components) {
  const int32_t n = static_cast<int32_t>(t.rows());
  std::vector<int32_t> index(n, -1), low(n, 0), comp(n, -1), stack;
  std::vector<char> on_stack(n, 0);
  struct Frame {
    int32_t v;
    RowSparse::InnerIterator it;
  };
  std::vector<Frame> call;
  int32_t counter = 0, ncomp = 0;
  for (int32_t root = 0; root < n; ++root) {
    if (index[root] >= 0) continue;
    call.push_back({root, RowSparse::InnerIterator(t, root)});
    index[root] = low[root] = counter++;
    stack.push_back(root);
    on_stack[root] = 1;
    while (!call.empty()) {
      Frame& f = call.back();
      bool descended = false;
      for (; f.it; ++f.it) {
        const int32_t w = static_cast<int32_t>(f.it.col());
        if (w == f.v || f.it.value() <= 0.0) continue;
        if (index[w] < 0) {
          ++f.it;
          index[w] = low[w] = counter++;
          stack.push_back(w);
          on_stack[w] = 1;
          call.push_back({w, RowSparse::InnerIterator(t, w)});
          descended = true;
          break;
        }
        if (on_stack[w]) low[f.v] = std::min(low[f.v], index[w]);
      }
      if (descended) continue;
      const int32_t v = f.v;
      if (low[v] == index[v]) {
        int32_t w;
        do {
          w = stack.back();
          stack.pop_back();
          on_stack[w] = 0;
          comp[w] = ncomp;
        } while (w != v);
        ++ncomp;
      }
      call.pop_back();
      if (!call.empty()) low[call.back().v] = std::min(low[call.back().v], low[v]);
    }
  }
  *num_components = ncomp;
  return comp;
}

// The submatrix a(rows, cols) for index lists (position maps given).
SparseMatrix Submatrix(const SparseMatrix& a, const std::vector<int32_t>& row_pos,
                       const std::vector<int32_t>& col_pos, int32_t nrows, int32_t ncols,
                       bool transpose) {
  std::vector<Eigen::Triplet<double>> trip;
  for (int k = 0; k < a.outerSize(); ++k) {
    for (SparseMatrix::InnerIterator it(a, k); it; ++it) {
      const int32_t r = row_pos[it.row()], c = col_pos[it.col()];
      if (r < 0 || c < 0) continue;
      if (transpose) {
        trip.emplace_back(c, r, it.value());
      } else {
        trip.emplace_back(r, c, it.value());
      }
    }
  }
  SparseMatrix out(transpose ? ncols : nrows, transpose ? nrows : ncols);
  out.setFromTriplets(trip.begin(), trip.end());
  out.makeCompressed();
  return out;
}

// `m` must outlive `lu` (UMFPACK keeps a reference for its solves).
void Configure(EigenLu*) {}
// A = I - T has a diagonal 1 - T_jj that can be tiny next to its off-diagonal
// entries (a sample that dominates its own neighbour average); UMFPACK's
// symmetric strategy would prefer those diagonal pivots (residuals ~1e-8
// measured on 2D LQG); the unsymmetric strategy pivots by column and keeps
// residuals at round-off.
void Configure(UmfpackLu* lu) {
  lu->umfpackControl()(UMFPACK_STRATEGY) = UMFPACK_STRATEGY_UNSYMMETRIC;
}

template <class Lu>
absl::Status Factorize(const SparseMatrix& m, const char* what, Lu* lu) {
  Configure(lu);
  lu->analyzePattern(m);
  lu->factorize(m);
  if (lu->info() != Eigen::Success) {
    return absl::InternalError(absl::StrCat("eco_r projector: sparse LU of ", what,
                                            " failed: ", LuError(*lu)));
  }
  return absl::OkStatus();
}

// The transient block A_TT^T and its LU, shared between the projector and
// the thread that factorises it and solves with it (RunAbandonable): after a
// cancel that thread may outlive Create, and frees both when it ends. The
// matrix is declared first: UMFPACK's solves refer to it, so it goes last.
template <class Lu>
struct TransientLu {
  SparseMatrix att_t;
  Lu lu;
};

// lu^{-1} rhs, run through RunAbandonable (inputs and output shared with the
// solving thread so that an abandoned solve touches only what it owns).
template <class Lu>
absl::StatusOr<Matrix> AbandonableSolve(const std::shared_ptr<TransientLu<Lu>>& block,
                                        Matrix rhs, const std::function<absl::Status()>& poll) {
  auto in = std::make_shared<Matrix>(std::move(rhs));
  auto out = std::make_shared<Matrix>();
  CRIRL_RETURN_IF_ERROR(RunAbandonable(
      [block, in, out] {
        *out = block->lu.solve(*in);
        return absl::OkStatus();
      },
      poll));
  return std::move(*out);  // the solving thread has finished with it
}

}  // namespace

absl::Status EcoRProjectorOptions::Validate() const {
  if (!(closed_class_tolerance >= 0.0 && closed_class_tolerance < 0.5)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "projector.closed_class_tolerance: ", closed_class_tolerance, " is outside [0, 0.5)"));
  }
  if (!(intersection_tolerance > 0.0 && intersection_tolerance < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "projector.intersection_tolerance: ", intersection_tolerance, " is outside (0, 1)"));
  }
  if (!(prune_tolerance >= 0.0 && prune_tolerance < 1e-3)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "projector.prune_tolerance: ", prune_tolerance, " is outside [0, 1e-3)"));
  }
  if (sparse_lu != SparseLuBackend::kUmfpack && sparse_lu != SparseLuBackend::kEigen) {
    return absl::InvalidArgumentError("projector.sparse_lu: unknown backend");
  }
  if (!(complement_tolerance > 0.0 && complement_tolerance < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "projector.complement_tolerance: ", complement_tolerance, " is outside (0, 1)"));
  }
  return absl::OkStatus();
}

absl::StatusOr<EcoRProjector> EcoRProjector::Create(const SparseMatrix& op,
                                                    ConstMatrixRef score_range,
                                                    const EcoRProjectorOptions& options,
                                                    const ProgressCallback& progress) {
  if (options.sparse_lu == SparseLuBackend::kEigen)
    return CreateWith<EigenLu>(op, score_range, options, progress);
  return CreateWith<UmfpackLu>(op, score_range, options, progress);
}

template <class Lu>
absl::StatusOr<EcoRProjector> EcoRProjector::CreateWith(const SparseMatrix& op,
                                                        ConstMatrixRef score_range,
                                                        const EcoRProjectorOptions& options,
                                                        const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  const int32_t n = static_cast<int32_t>(op.rows());
  if (op.cols() != n || score_range.rows() != n) {
    return absl::InvalidArgumentError(absl::StrCat("projector: operator is ", op.rows(), " x ",
                                                   op.cols(), ", score range has ",
                                                   score_range.rows(), " rows"));
  }
  if (n == 0) return absl::InvalidArgumentError("projector: no visited pairs");
  int32_t out_pruned_entries = 0;
  // T = I - A, row-major for the graph and the row sums. Entries of T below
  // prune_tolerance are dropped, and the solves below use A' = I - T' with
  // the pruned T': a perturbation of at most prune_tolerance per entry that
  // removes numerically absent edges (kernel weights that underflowed to
  // ~1e-300 make samples look transient while A has an exactly zero row).
  RowSparse t(n, n);
  SparseMatrix a(n, n);
  {
    SparseMatrix ident(n, n);
    ident.setIdentity();
    SparseMatrix tc = ident - op;
    int32_t pruned = 0;
    tc.prune([&](const Eigen::Index&, const Eigen::Index&, const double& value) {
      const bool keep = std::abs(value) > options.prune_tolerance;
      if (!keep) ++pruned;
      return keep;
    });
    out_pruned_entries = pruned;
    t = tc;
    t.makeCompressed();
  }
  constexpr double kNegativeSlack = 1e-12;
  Vector row_sum = Vector::Zero(n);
  for (int32_t i = 0; i < n; ++i) {
    for (RowSparse::InnerIterator it(t, i); it; ++it) {
      if (it.value() < -kNegativeSlack) {
        return absl::InvalidArgumentError(
            absl::StrCat("projector: I - A has a negative entry ", it.value(), " at (", i, ", ",
                         it.col(), "); A must be I minus a sub-stochastic matrix"));
      }
      row_sum(i) += it.value();
    }
    if (row_sum(i) > 1.0 + 1e-9) {
      return absl::InvalidArgumentError(absl::StrCat(
          "projector: row ", i, " of I - A sums to ", row_sum(i), " > 1"));
    }
  }

  EcoRProjector out;
  EcoRProjectorSummary& s = out.summary_;
  s.num_pairs = n;
  s.score_rank = static_cast<int32_t>(score_range.cols());
  s.closed_class_tolerance = options.closed_class_tolerance;
  s.pruned_entries = out_pruned_entries;

  // Closed classes: components whose rows keep all but closed_class_tolerance
  // of their mass inside the component (leaks and missing mass together).
  // Those are the singular blocks of A up to that tolerance; their leaking
  // entries are dropped from A' so that the block structure is exact.
  int32_t ncomp = 0;
  const std::vector<int32_t> comp = StronglyConnectedComponents(t, &ncomp);
  s.num_classes = ncomp;
  Vector inside = Vector::Zero(n);
  for (int32_t i = 0; i < n; ++i)
    for (RowSparse::InnerIterator it(t, i); it; ++it)
      if (comp[it.col()] == comp[i]) inside(i) += it.value();
  std::vector<double> deficit(ncomp, 0.0), min_deficit(ncomp, 1.0);
  for (int32_t i = 0; i < n; ++i) {
    deficit[comp[i]] = std::max(deficit[comp[i]], std::abs(1.0 - inside(i)));
    min_deficit[comp[i]] = std::min(min_deficit[comp[i]], 1.0 - inside(i));
  }
  std::vector<int32_t> class_of_comp(ncomp, -1);
  int32_t f = 0;
  s.min_transient_row_deficit = 1.0;
  for (int32_t c = 0; c < ncomp; ++c) {
    if (deficit[c] <= options.closed_class_tolerance) {
      class_of_comp[c] = f++;
      s.max_closed_row_deficit = std::max(s.max_closed_row_deficit, deficit[c]);
    } else {
      s.min_transient_row_deficit = std::min(s.min_transient_row_deficit, min_deficit[c]);
    }
  }
  s.num_closed_classes = f;
  {
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(static_cast<size_t>(t.nonZeros()) + n);
    for (int32_t i = 0; i < n; ++i) {
      trip.emplace_back(i, i, 1.0);
      const bool closed = class_of_comp[comp[i]] >= 0;
      for (RowSparse::InnerIterator it(t, i); it; ++it) {
        if (closed && comp[it.col()] != comp[i]) continue;
        trip.emplace_back(i, static_cast<int>(it.col()), -it.value());
      }
    }
    a.setFromTriplets(trip.begin(), trip.end());
    a.makeCompressed();
  }
  // Positions: transient pairs, and each class's pairs.
  std::vector<int32_t> tpos(n, -1), cpos(n, -1), cls(n, -1);
  std::vector<std::vector<int32_t>> members(f);
  int32_t nt = 0;
  for (int32_t i = 0; i < n; ++i) {
    const int32_t c = class_of_comp[comp[i]];
    if (c < 0) {
      tpos[i] = nt++;
    } else {
      cls[i] = c;
      cpos[i] = static_cast<int32_t>(members[c].size());
      members[c].push_back(i);
    }
  }
  s.num_transient_pairs = nt;

  // The transient block's sparse LU cannot be interrupted and takes seconds
  // at 1e6 samples: with a callback it runs on its own thread while this one
  // polls (core/abandonable_call.h), and so do the solves with it.
  const std::function<absl::Status()> poll_lu =
      progress ? std::function<absl::Status()>([&progress] {
        return ReportProgress(progress, {"eco_r", 0.4, "transient block LU"});
      })
               : std::function<absl::Status()>();
  std::shared_ptr<TransientLu<Lu>> transient;
  if (nt > 0) {
    CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.4, "transient block LU"}));
    transient = std::make_shared<TransientLu<Lu>>();
    transient->att_t = Submatrix(a, tpos, tpos, nt, nt, /*transpose=*/true);
    CRIRL_RETURN_IF_ERROR(RunAbandonable(
        [transient, hook = progress ? options.before_transient_factorization
                                    : std::function<void()>()] {
          if (hook) hook();
          return Factorize(transient->att_t, "A^T on the transient pairs", &transient->lu);
        },
        poll_lu));
  }
  // Per class c: A_cc^T from the class's own columns (O(nnz) over all
  // classes), and the reduced system without local index 0, non-singular for
  // an irreducible stochastic block. mu_c (null(A^T)) is stored sparse.
  std::vector<Lu> lu_class(f);
  std::vector<SparseMatrix> reduced_class(f);
  std::vector<Eigen::Triplet<double>> mu_trip;
  for (int32_t c = 0; c < f; ++c) {
    if (c % 256 == 0) CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.4, "classes"}));
    const int32_t m = static_cast<int32_t>(members[c].size());
    if (m == 1) {
      mu_trip.emplace_back(members[c][0], c, 1.0);
      continue;
    }
    std::vector<Eigen::Triplet<double>> trip, red;
    for (int32_t q = 0; q < m; ++q) {
      for (SparseMatrix::InnerIterator it(a, members[c][q]); it; ++it) {
        if (cls[it.row()] != c) continue;
        // a(i, j) = A_cc(cpos[i], q)  ->  A_cc^T(q, cpos[i])
        trip.emplace_back(q, cpos[it.row()], it.value());
      }
    }
    Vector rhs = Vector::Zero(m - 1);
    for (const auto& t3 : trip) {
      if (t3.row() > 0 && t3.col() > 0) red.emplace_back(t3.row() - 1, t3.col() - 1, t3.value());
      if (t3.row() > 0 && t3.col() == 0) rhs(t3.row() - 1) -= t3.value();
    }
    SparseMatrix& reduced = reduced_class[c];
    reduced.resize(m - 1, m - 1);
    reduced.setFromTriplets(red.begin(), red.end());
    reduced.makeCompressed();
    if (absl::Status st = Factorize(reduced, "a closed class of A^T", &lu_class[c]); !st.ok())
      return st;
    const Vector rest = lu_class[c].solve(rhs);
    const double norm = std::sqrt(1.0 + rest.squaredNorm());
    mu_trip.emplace_back(members[c][0], c, 1.0 / norm);
    for (int32_t q = 1; q < m; ++q) mu_trip.emplace_back(members[c][q], c, rest(q - 1) / norm);
  }
  out.mu_.resize(n, f);
  out.mu_.setFromTriplets(mu_trip.begin(), mu_trip.end());
  out.mu_.makeCompressed();

  // range(U) cap range(A^T) = U null(H^T U), H = [h_1..h_f] the absorption
  // probabilities spanning null(A): h_c = 1 on class c, 0 on other classes,
  // A_TT h_T = -A_Tc 1_c on the transient pairs. H^T U needs only
  // z = A_TT^{-T} U_T (r solves, not f): h_T^T U_T = (-A_Tc 1_c)^T z.
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.45, "intersection"}));
  Matrix v = score_range;
  const Eigen::Index r = score_range.cols();
  if (f > 0 && r > 0) {
    Matrix x = Matrix::Zero(f, r);
    for (int32_t i = 0; i < n; ++i)
      if (cls[i] >= 0) x.row(cls[i]) += score_range.row(i);
    if (nt > 0) {
      Matrix ut(nt, r);
      for (int32_t i = 0; i < n; ++i)
        if (tpos[i] >= 0) ut.row(tpos[i]) = score_range.row(i);
      CRIRL_ASSIGN_OR_RETURN(const Matrix z, AbandonableSolve(transient, std::move(ut), poll_lu));
      for (int k = 0; k < a.outerSize(); ++k)
        for (SparseMatrix::InnerIterator it(a, k); it; ++it)
          if (tpos[it.row()] >= 0 && cls[it.col()] >= 0)
            x.row(cls[it.col()]) -= it.value() * z.row(tpos[it.row()]);
    }
    // Scale rows by the class part of ||h_c|| (sqrt of the class size), so
    // the singular values are comparable with cosines.
    for (int32_t c = 0; c < f; ++c) x.row(c) /= std::sqrt(static_cast<double>(members[c].size()));
    Eigen::JacobiSVD<Matrix> svd(x, Eigen::ComputeFullV);
    const Vector& sv = svd.singularValues();
    int32_t dropped = 0;
    while (dropped < sv.size() && sv(dropped) > options.intersection_tolerance) ++dropped;
    s.intersection_dropped = dropped;
    v = score_range * svd.matrixV().rightCols(r - dropped);
  }

  // Particular solutions of A^T Y = V.
  const Eigen::Index nv = v.cols();
  Matrix y = Matrix::Zero(n, nv);
  if (nv > 0) {
    if (nt > 0) {
      Matrix vt(nt, nv);
      for (int32_t i = 0; i < n; ++i)
        if (tpos[i] >= 0) vt.row(tpos[i]) = v.row(i);
      CRIRL_ASSIGN_OR_RETURN(const Matrix yt, AbandonableSolve(transient, std::move(vt), poll_lu));
      for (int32_t i = 0; i < n; ++i)
        if (tpos[i] >= 0) y.row(i) = yt.row(tpos[i]);
    }
    if (f > 0) {
      // Class rows: A_cc^T y_c = v_c - (A^T y_T)_c.
      const Matrix rhs_all = v - a.transpose() * y;
      for (int32_t c = 0; c < f; ++c) {
        if (c % 256 == 0) CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.45, "solves"}));
        const int32_t m = static_cast<int32_t>(members[c].size());
        if (m == 1) continue;  // A_cc = 0 and (consistency) rhs = 0: y_c = 0
        Matrix rhs(m - 1, nv);
        for (int32_t q = 1; q < m; ++q) rhs.row(q - 1) = rhs_all.row(members[c][q]);
        const Matrix yc = lu_class[c].solve(rhs);
        for (int32_t q = 1; q < m; ++q) y.row(members[c][q]) = yc.row(q - 1);
      }
    }
    const double vmax = v.cwiseAbs().maxCoeff();
    s.solve_residual =
        vmax > 0.0 ? (Matrix(a.transpose() * y) - v).cwiseAbs().maxCoeff() / vmax : 0.0;
  }

  // Complement = [orth(Y - Mu Mu^T Y), Mu]: the mu_c have disjoint supports,
  // so after normalisation they are already orthonormal.
  int32_t qy = 0;
  if (nv > 0) {
    Matrix gen = y - out.mu_ * (out.mu_.transpose() * y);
    for (Eigen::Index j = 0; j < gen.cols(); ++j) {
      const double norm = gen.col(j).norm();
      if (norm > 0.0) gen.col(j) /= norm;
    }
    Eigen::ColPivHouseholderQR<Matrix> qr(gen);
    qr.setThreshold(options.complement_tolerance);
    qy = static_cast<int32_t>(qr.rank());
    out.q_ = qr.householderQ() * Matrix::Identity(n, qy);
  } else {
    out.q_ = Matrix(n, 0);
  }
  s.complement_dimension = qy + f;
  s.dimension = n - s.complement_dimension;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

Matrix EcoRProjector::ComplementTransposeTimes(ConstMatrixRef y) const {
  Matrix out(q_.cols() + mu_.cols(), y.cols());
  out.topRows(q_.cols()) = q_.transpose() * y;
  out.bottomRows(mu_.cols()) = mu_.transpose() * y;
  return out;
}

Matrix EcoRProjector::ComplementTransposeTimes(const SparseMatrix& y) const {
  Matrix out(q_.cols() + mu_.cols(), y.cols());
  out.topRows(q_.cols()) = (y.transpose() * q_).transpose();
  out.bottomRows(mu_.cols()) = Matrix(SparseMatrix(mu_.transpose() * y));
  return out;
}

Matrix EcoRProjector::Apply(ConstMatrixRef y) const {
  Matrix out = y - q_ * (q_.transpose() * y);
  if (mu_.cols() > 0) out -= mu_ * (mu_.transpose() * y);
  return out;
}

}  // namespace crirl
