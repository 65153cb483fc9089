// Over 500 lines by choice: the projector's construction is one algorithm
// (closed classes, the transient LU, the range(U) cap range(A^T) step, the
// complement's orthonormalisation; header comment) over the three sparse LU
// back ends of core/linalg/sparse_lu.h and two sample orders, and its steps
// share the same index maps; split, each piece would need those maps passed
// through an interface.
#include "core/steps/eco_r_projector.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Householder>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "absl/strings/str_cat.h"
#include "core/base/abandonable_call.h"
#include "core/base/status_macros.h"
#include "core/linalg/pivoted_qr.h"
#include "core/linalg/sparse_lu.h"
#include "core/linalg/thin_householder_q.h"
#include "core/linalg/strongly_connected_components.h"

namespace crirl {
namespace {

// A block of A^T to factorise (the transient block, or a closed class without
// its first pair) and its LU, shared between the projector and the thread
// that factorises it and solves with it (RunAbandonable): after a cancel that
// thread may outlive Create, and frees both when it ends. The matrix is
// declared first: UMFPACK's solves refer to it, so it goes last.
template <class Lu>
struct FactoredBlock {
  SparseMatrix matrix;
  Lu lu;
  // Closed classes of at most kDenseClassSize pairs: a dense partial-pivot
  // LU instead (the sparse libraries' per-call setup dominated the 7117
  // small classes of 1e6 1D LQG samples).
  bool dense = false;
  Eigen::PartialPivLU<Matrix> dense_lu;
  Matrix Solve(Matrix rhs) const {
    if (dense) return dense_lu.solve(rhs);
    if constexpr (std::is_same_v<Lu, KluLu>) {
      return lu.solve(std::move(rhs));  // in place
    } else {
      return lu.solve(rhs);
    }
  }
};

absl::Status FactorizeBlock(const char* what, FactoredBlock<KluLu>* b) {
  return Factorize(b->matrix, what, &b->lu);
}
absl::Status FactorizeBlock(const char* what, FactoredBlock<UmfpackLu>* b) {
  return Factorize(b->matrix, what, &b->lu);
}
absl::Status FactorizeBlock(const char* what, FactoredBlock<EigenLu>* b) {
  return Factorize(b->matrix, what, &b->lu);
}

constexpr int32_t kDenseClassSize = 128;

// Closed classes at least this large are factorised and solved on their own
// thread as the transient block is (a single 1e6-sample class would take
// seconds); smaller ones inline, polled every 256 classes.
constexpr int32_t kThreadedClassSize = 20000;

// lu^{-1} rhs, through RunAbandonable when `poll` is set (inputs and output
// shared with the solving thread, so an abandoned solve touches only what it
// owns).
template <class Lu>
absl::StatusOr<Matrix> BlockSolve(const std::shared_ptr<FactoredBlock<Lu>>& block, Matrix rhs,
                                  const std::function<absl::Status()>& poll) {
  if (!poll) return block->Solve(std::move(rhs));
  auto in = std::make_shared<Matrix>(std::move(rhs));
  auto out = std::make_shared<Matrix>();
  CRIRL_RETURN_IF_ERROR(RunAbandonable(
      [block, in, out] {
        *out = block->Solve(*in);
        return absl::OkStatus();
      },
      poll));
  return std::move(*out);  // the solving thread has finished with it
}

// (I - T)^T y for T given as rows: row i of T scatters into the rows j of the
// result, the diagonal 1 - T_ii as one term, in the order of i (as a
// column-major I - T's transpose-times would sum).
Matrix IdentityMinusTransposeTimes(const RowSparseMatrix& t, const Matrix& y) {
  Matrix out = Matrix::Zero(y.rows(), y.cols());
  for (Eigen::Index i = 0; i < t.outerSize(); ++i) {
    bool diagonal = false;
    for (RowSparseMatrix::InnerIterator it(t, i); it; ++it) {
      if (it.col() == i) {
        out.row(i) += (1.0 - it.value()) * y.row(i);
        diagonal = true;
      } else {
        out.row(it.col()) += (-it.value()) * y.row(i);
      }
    }
    if (!diagonal) out.row(i) += y.row(i);
  }
  return out;
}

absl::Status CheckShapes(Eigen::Index rows, Eigen::Index cols, Eigen::Index range_rows) {
  if (cols == rows && range_rows == rows) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat("projector: operator is ", rows, " x ", cols,
                                                 ", score range has ", range_rows, " rows"));
}

// P^T T P, in place: row p of the result is row old_of_new[p] of *t, its
// columns renamed by new_of_old (the inverse permutation) and sorted.
// Polled every 65536 rows.
absl::Status Relabel(std::span<const uint32_t> old_of_new, std::span<const uint32_t> new_of_old,
                     const std::function<absl::Status()>& poll, RowSparseMatrix* t) {
  const Eigen::Index n = t->rows();
  RowSparseMatrix relabelled(n, n);
  relabelled.resizeNonZeros(t->nonZeros());
  int* outer = relabelled.outerIndexPtr();
  int* inner = relabelled.innerIndexPtr();
  double* value = relabelled.valuePtr();
  std::vector<std::pair<int, double>> row;
  Eigen::Index pos = 0;
  for (Eigen::Index p = 0; p < n; ++p) {
    if (p % 65536 == 0) CRIRL_RETURN_IF_ERROR(poll());
    outer[p] = static_cast<int>(pos);
    row.clear();
    for (RowSparseMatrix::InnerIterator it(*t, old_of_new[p]); it; ++it)
      row.emplace_back(static_cast<int>(new_of_old[it.col()]), it.value());
    std::sort(row.begin(), row.end());
    for (const auto& [col, val] : row) {
      inner[pos] = col;
      value[pos++] = val;
    }
  }
  outer[n] = static_cast<int>(pos);
  t->swap(relabelled);
  return absl::OkStatus();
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
  if (sparse_lu != SparseLuBackend::kKlu && sparse_lu != SparseLuBackend::kUmfpack &&
      sparse_lu != SparseLuBackend::kEigen) {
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
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  CRIRL_RETURN_IF_ERROR(CheckShapes(op.rows(), op.cols(), score_range.rows()));
  const Eigen::Index n = op.rows();
  // T = I - A, row-major for the graph, the row sums and the blocks.
  RowSparseMatrix t;
  {
    SparseMatrix ident(n, n);
    ident.setIdentity();
    const SparseMatrix tc = ident - op;
    t = tc;
  }
  return CreateFromTransition(std::move(t), score_range, options, progress, {});
}

absl::StatusOr<EcoRProjector> EcoRProjector::CreateFromTransition(
    RowSparseMatrix&& transition, ConstMatrixRef score_range, const EcoRProjectorOptions& options,
    const ProgressCallback& progress, std::span<const uint32_t> banded_order) {
  RowSparseMatrix t;
  t.swap(transition);
  return CreateWithBackend(t, score_range, options, progress, banded_order, false);
}

absl::StatusOr<EcoRProjector> EcoRProjector::CreateFromBandedTransition(
    RowSparseMatrix&& banded_transition, std::span<const uint32_t> banded_order,
    ConstMatrixRef score_range, const EcoRProjectorOptions& options,
    const ProgressCallback& progress) {
  if (banded_order.empty()) {
    return absl::InvalidArgumentError("projector: banded_transition needs its banded_order");
  }
  RowSparseMatrix t;
  t.swap(banded_transition);
  return CreateWithBackend(t, score_range, options, progress, banded_order, true);
}

absl::StatusOr<EcoRProjector> EcoRProjector::CreateWithBackend(
    RowSparseMatrix& t, ConstMatrixRef score_range, const EcoRProjectorOptions& options,
    const ProgressCallback& progress, std::span<const uint32_t> banded_order, bool relabelled) {
  if (options.sparse_lu == SparseLuBackend::kEigen)
    return CreateWith<EigenLu>(t, score_range, options, progress, banded_order, relabelled);
  if (options.sparse_lu == SparseLuBackend::kUmfpack)
    return CreateWith<UmfpackLu>(t, score_range, options, progress, banded_order, relabelled);
  return CreateWith<KluLu>(t, score_range, options, progress, banded_order, relabelled);
}

template <class Lu>
absl::StatusOr<EcoRProjector> EcoRProjector::CreateWith(RowSparseMatrix& t,
                                                        ConstMatrixRef score_range_in,
                                                        const EcoRProjectorOptions& options,
                                                        const ProgressCallback& progress,
                                                        std::span<const uint32_t> banded_order,
                                                        bool relabelled) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  CRIRL_RETURN_IF_ERROR(CheckShapes(t.rows(), t.cols(), score_range_in.rows()));
  const int32_t n = static_cast<int32_t>(t.rows());
  if (n == 0) return absl::InvalidArgumentError("projector: no visited pairs");
  const bool ordered = options.use_banded_order && !banded_order.empty();
  // rank: the inverse of banded_order (pair i sits at position rank[i]).
  std::vector<uint32_t> rank;
  if (!banded_order.empty()) {
    if (banded_order.size() != static_cast<size_t>(n)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "projector: banded_order has ", banded_order.size(), " entries for ", n, " pairs"));
    }
    const uint32_t unset = static_cast<uint32_t>(n);
    rank.assign(n, unset);
    for (uint32_t p = 0; p < static_cast<uint32_t>(n); ++p) {
      const uint32_t i = banded_order[p];
      if (i >= unset || rank[i] != unset) {
        return absl::InvalidArgumentError("projector: banded_order is not a permutation");
      }
      rank[i] = p;
    }
  }
  // Each O(nnz) step below takes well under a second at 1e6 samples; the
  // callback is asked between them.
  auto poll = [&progress](const char* what) {
    return ReportProgress(progress, {"eco_r", 0.38, what});
  };
  const std::function<absl::Status()> poll_relabelling = [&poll] { return poll("relabelling"); };
  if (relabelled && !ordered) {
    // The reference path: back to pair order.
    CRIRL_RETURN_IF_ERROR(Relabel(rank, banded_order, poll_relabelling, &t));
    relabelled = false;
  }
  // The pair behind row / column i of t, for the messages below.
  const auto pair = [&](Eigen::Index i) -> int64_t { return relabelled ? banded_order[i] : i; };
  CRIRL_RETURN_IF_ERROR(poll("closed classes"));
  // Entries of T below prune_tolerance are dropped (in place), and the solves
  // below use A' = I - T' with the pruned T': a perturbation of at most
  // prune_tolerance per entry that removes numerically absent edges (kernel
  // weights that underflowed to ~1e-300 make samples look transient while A
  // has an exactly zero row).
  int32_t pruned = 0;
  t.prune([&](const Eigen::Index&, const Eigen::Index&, const double& value) {
    const bool keep = std::abs(value) > options.prune_tolerance;
    if (!keep) ++pruned;
    return keep;
  });
  constexpr double kNegativeSlack = 1e-12;
  Vector row_sum = Vector::Zero(n);
  for (int32_t i = 0; i < n; ++i) {
    for (RowSparseMatrix::InnerIterator it(t, i); it; ++it) {
      if (it.value() < -kNegativeSlack) {
        return absl::InvalidArgumentError(
            absl::StrCat("projector: I - A has a negative entry ", it.value(), " at (", pair(i),
                         ", ", pair(it.col()), "); A must be I minus a sub-stochastic matrix"));
      }
      row_sum(i) += it.value();
    }
    if (row_sum(i) > 1.0 + 1e-9) {
      return absl::InvalidArgumentError(absl::StrCat(
          "projector: row ", pair(i), " of I - A sums to ", row_sum(i), " > 1"));
    }
  }

  CRIRL_RETURN_IF_ERROR(poll("relabelling"));
  // In banded_order, everything below works on T relabelled by it, P^T T P
  // with pair p = banded_order[p] (rows in that order, columns mapped and
  // sorted), and on U's rows in that order; Q and Mu are mapped back at the
  // end (CreateFromBandedTransition's T comes relabelled). The relabelled T
  // is local in memory: the graph search, the class sums and the transient
  // block no longer jump across n-long arrays (at 1e7 samples those cache
  // misses were a third of the projector's time).
  Matrix relabelled_range;
  if (ordered) {
    if (!relabelled) CRIRL_RETURN_IF_ERROR(Relabel(banded_order, rank, poll_relabelling, &t));
    relabelled_range.resize(n, score_range_in.cols());
    for (int32_t p = 0; p < n; ++p) relabelled_range.row(p) = score_range_in.row(banded_order[p]);
  }
  std::vector<uint32_t>().swap(rank);
  CRIRL_RETURN_IF_ERROR(poll("strongly connected components"));
  using RangeRef = Eigen::Ref<const Matrix>;
  const RangeRef score_range = ordered ? RangeRef(relabelled_range) : RangeRef(score_range_in);

  EcoRProjector out;
  EcoRProjectorSummary& s = out.summary_;
  s.num_pairs = n;
  s.score_rank = static_cast<int32_t>(score_range.cols());
  s.closed_class_tolerance = options.closed_class_tolerance;
  s.pruned_entries = pruned;

  // Closed classes: components whose rows keep all but closed_class_tolerance
  // of their mass inside the component (leaks and missing mass together).
  // Those are the singular blocks of A up to that tolerance; their leaking
  // entries are dropped from T' (in place) so that the block structure is
  // exact.
  int32_t ncomp = 0;
  const std::vector<int32_t> comp = StronglyConnectedComponents(t, &ncomp);
  CRIRL_RETURN_IF_ERROR(poll("closed classes"));
  s.num_classes = ncomp;
  Vector inside = Vector::Zero(n);
  for (int32_t i = 0; i < n; ++i)
    for (RowSparseMatrix::InnerIterator it(t, i); it; ++it)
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
  t.prune([&](const Eigen::Index& i, const Eigen::Index& j, const double&) {
    return class_of_comp[comp[i]] < 0 || comp[j] == comp[i];
  });
  // Positions: transient pairs, and each class's pairs.
  std::vector<int32_t> tpos(n, -1), cpos(n, -1), cls(n, -1);
  std::vector<std::vector<int32_t>> members(f);
  for (int32_t i = 0; i < n; ++i) {
    const int32_t c = class_of_comp[comp[i]];
    if (c >= 0) {
      cls[i] = c;
      cpos[i] = static_cast<int32_t>(members[c].size());
      members[c].push_back(i);
    }
  }
  if (ordered) {
    // Each class's pairs in original index order, as without the order: the
    // first (the one its reduced system leaves out) matters because a closed
    // class is stochastic only to closed_class_tolerance (on the
    // ill-conditioned 1D chains another choice moved the reward by 0.5 %),
    // and the same order gives the same dense LUs, pivots and all.
    for (std::vector<int32_t>& m : members) {
      std::sort(m.begin(), m.end(),
                [&](int32_t a, int32_t b) { return banded_order[a] < banded_order[b]; });
      for (size_t q = 0; q < m.size(); ++q) cpos[m[q]] = static_cast<int32_t>(q);
    }
  }
  int32_t nt = 0;
  for (int32_t i = 0; i < n; ++i)
    if (cls[i] < 0) tpos[i] = nt++;
  s.num_transient_pairs = nt;

  // The transient block's sparse LU cannot be interrupted and takes seconds
  // at 1e6 samples: with a callback it runs on its own thread while this one
  // polls (core/base/abandonable_call.h), and so do the solves with it.
  // The polls of the calls that run abandonable report where the phase is,
  // so the fraction never goes back: 0.4 up to the transient block's LU,
  // 0.45 from the intersection on.
  auto make_poll = [&progress](double fraction, const char* what) {
    return progress ? std::function<absl::Status()>([&progress, fraction, what] {
      return ReportProgress(progress, {"eco_r", fraction, what});
    })
                    : std::function<absl::Status()>();
  };
  const std::function<absl::Status()> poll_lu = make_poll(0.4, "transient block LU");
  const std::function<absl::Status()> poll_solves = make_poll(0.45, "transient block solves");
  const std::function<absl::Status()> poll_classes = make_poll(0.45, "classes");
  std::shared_ptr<FactoredBlock<Lu>> transient;
  if (nt > 0) {
    CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.4, "transient block LU"}));
    // A_TT^T in compressed columns is A_TT in compressed rows: read straight
    // off T's rows (sorted columns; tpos keeps their order), with the
    // diagonal 1 - T_ii merged in at its place.
    transient = std::make_shared<FactoredBlock<Lu>>();
    s.given_order = ordered && UseGivenOrder(&transient->lu);
    SparseMatrix& att_t = transient->matrix;
    Eigen::Index nnz = nt;
    for (int32_t i = 0; i < n; ++i)
      if (tpos[i] >= 0)
        for (RowSparseMatrix::InnerIterator it(t, i); it; ++it)
          if (tpos[it.col()] >= 0 && it.col() != i) ++nnz;
    att_t.resize(nt, nt);
    att_t.resizeNonZeros(nnz);
    int* outer = att_t.outerIndexPtr();
    int* inner = att_t.innerIndexPtr();
    double* value = att_t.valuePtr();
    Eigen::Index pos = 0;
    for (int32_t i = 0; i < n; ++i) {
      const int32_t ti = tpos[i];
      if (ti < 0) continue;
      outer[ti] = static_cast<int>(pos);
      bool diagonal = false;
      auto put_diagonal = [&](double t_ii) {
        inner[pos] = ti;
        value[pos++] = 1.0 - t_ii;
        diagonal = true;
      };
      for (RowSparseMatrix::InnerIterator it(t, i); it; ++it) {
        const int32_t tj = tpos[it.col()];
        if (tj < 0) continue;
        if (it.col() == i) {
          put_diagonal(it.value());
          continue;
        }
        if (!diagonal && it.col() > i) put_diagonal(0.0);
        inner[pos] = tj;
        value[pos++] = -it.value();
      }
      if (!diagonal) put_diagonal(0.0);
    }
    outer[nt] = static_cast<int>(pos);
    CRIRL_RETURN_IF_ERROR(RunAbandonable(
        [transient, hook = progress ? options.before_transient_factorization
                                    : std::function<void()>()] {
          if (hook) hook();
          return FactorizeBlock("A^T on the transient pairs", transient.get());
        },
        poll_lu));
  }
  // range(U) cap range(A^T) = U null(H^T U), H = [h_1..h_f] the absorption
  // probabilities spanning null(A): h_c = 1 on class c, 0 on other classes,
  // A_TT h_T = -A_Tc 1_c on the transient pairs. H^T U needs only
  // z = A_TT^{-T} U_T (r solves, not f): h_T^T U_T = (-A_Tc 1_c)^T z.
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.45, "intersection"}));
  // V = U unless some direction of range(U) is dropped below; read in
  // place (a |D| x r copy per solve was a fresh allocation, page faults and
  // all, on every bootstrap replicate).
  Matrix intersected;
  bool use_intersected = false;
  const Eigen::Index r = score_range.cols();
  if (f > 0 && r > 0) {
    Matrix x = Matrix::Zero(f, r);
    for (int32_t i = 0; i < n; ++i)
      if (cls[i] >= 0) x.row(cls[i]) += score_range.row(i);
    if (nt > 0) {
      Matrix ut(nt, r);
      for (int32_t i = 0; i < n; ++i)
        if (tpos[i] >= 0) ut.row(tpos[i]) = score_range.row(i);
      CRIRL_ASSIGN_OR_RETURN(const Matrix z, BlockSolve(transient, std::move(ut), poll_solves));
      // A_Tc = -T_Tc: the transient rows' entries into closed classes.
      for (int32_t i = 0; i < n; ++i) {
        if (tpos[i] < 0) continue;
        for (RowSparseMatrix::InnerIterator it(t, i); it; ++it)
          if (cls[it.col()] >= 0) x.row(cls[it.col()]) -= (-it.value()) * z.row(tpos[i]);
      }
    }
    // Scale rows by the class part of ||h_c|| (sqrt of the class size), so
    // the singular values are comparable with cosines.
    for (int32_t c = 0; c < f; ++c) x.row(c) /= std::sqrt(static_cast<double>(members[c].size()));
    Eigen::JacobiSVD<Matrix> svd(x, Eigen::ComputeFullV);
    const Vector& sv = svd.singularValues();
    int32_t dropped = 0;
    while (dropped < sv.size() && sv(dropped) > options.intersection_tolerance) ++dropped;
    s.intersection_dropped = dropped;
    intersected = score_range * svd.matrixV().rightCols(r - dropped);
    use_intersected = true;
  }
  const RangeRef v = use_intersected ? RangeRef(intersected) : RangeRef(score_range);

  // Particular solutions of A^T Y = V: the transient rows first, then each
  // class's rows from A_cc^T y_c = v_c - (A^T y_T)_c, solved with the same
  // LU as the class's mu_c below.
  const Eigen::Index nv = v.cols();
  Matrix y;
  Matrix class_rhs;  // v - A^T y_T (its class rows are used)
  if (nv > 0 && nt == n) {
    // Every pair transient (tpos is the identity): Y = A^-T V, solved in
    // its own storage.
    CRIRL_ASSIGN_OR_RETURN(y, BlockSolve(transient, Matrix(v), poll_solves));
  } else if (nv > 0) {
    y.setZero(n, nv);
    if (nt > 0) {
      Matrix vt(nt, nv);
      for (int32_t i = 0; i < n; ++i)
        if (tpos[i] >= 0) vt.row(tpos[i]) = v.row(i);
      CRIRL_ASSIGN_OR_RETURN(const Matrix yt, BlockSolve(transient, std::move(vt), poll_solves));
      for (int32_t i = 0; i < n; ++i)
        if (tpos[i] >= 0) y.row(i) = yt.row(tpos[i]);
    }
    if (f > 0) class_rhs = v - IdentityMinusTransposeTimes(t, y);
  }
  transient.reset();  // an abandoned solve's thread may still hold it

  // Per class c: A_cc^T from the class's own rows of T (O(nnz) over all
  // classes), and the reduced system without local index 0, non-singular for
  // an irreducible stochastic block. mu_c (null(A^T)) is stored sparse. Each
  // class's LU is dropped once its solves are done: kept for all classes,
  // the dense ones alone held over 1 GiB at 1e7 samples.
  auto class_poll = [&](int32_t m) {
    return m >= kThreadedClassSize ? poll_classes : std::function<absl::Status()>();
  };
  std::vector<Eigen::Triplet<double>> mu_trip;
  mu_trip.reserve(static_cast<size_t>(n - nt));
  for (int32_t c = 0; c < f; ++c) {
    if (c % 256 == 0) CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.45, "classes"}));
    const int32_t m = static_cast<int32_t>(members[c].size());
    if (m == 1) {
      // A_cc = 0 and (consistency) the particular rhs is 0: y_c = 0.
      mu_trip.emplace_back(members[c][0], c, 1.0);
      continue;
    }
    // A_cc(p, cpos[j]) = [i = j] - T_ij for row i = members[c][p], i.e.
    // A_cc^T(cpos[j], p); without local index 0 it is the reduced system,
    // and -A_cc^T(q, 0) = T(members[c][0], members[c][q]) its right side.
    std::vector<Eigen::Triplet<double>> red;
    Vector rhs = Vector::Zero(m - 1);
    for (int32_t p = 0; p < m; ++p) {
      const int32_t i = members[c][p];
      bool diagonal = false;
      for (RowSparseMatrix::InnerIterator it(t, i); it; ++it) {
        if (cls[it.col()] != c) continue;
        const int32_t q = cpos[it.col()];
        const double a_pq = it.col() == i ? 1.0 - it.value() : -it.value();
        if (it.col() == i) diagonal = true;
        if (q > 0 && p > 0) red.emplace_back(q - 1, p - 1, a_pq);
        if (q > 0 && p == 0) rhs(q - 1) -= a_pq;
      }
      if (!diagonal && p > 0) red.emplace_back(p - 1, p - 1, 1.0);
    }
    auto block = std::make_shared<FactoredBlock<Lu>>();
    block->matrix.resize(m - 1, m - 1);
    block->matrix.setFromTriplets(red.begin(), red.end());
    block->matrix.makeCompressed();
    if (m <= kDenseClassSize) {
      block->dense = true;
      block->dense_lu.compute(Matrix(block->matrix));
      block->matrix = SparseMatrix();
    } else {
      CRIRL_RETURN_IF_ERROR(RunAbandonable(
          [block] { return FactorizeBlock("a closed class of A^T", block.get()); },
          class_poll(m)));
    }
    CRIRL_ASSIGN_OR_RETURN(const Matrix rest, BlockSolve(block, Matrix(rhs), class_poll(m)));
    const double norm = std::sqrt(1.0 + rest.squaredNorm());
    mu_trip.emplace_back(members[c][0], c, 1.0 / norm);
    for (int32_t q = 1; q < m; ++q) mu_trip.emplace_back(members[c][q], c, rest(q - 1, 0) / norm);
    if (nv > 0) {
      Matrix yrhs(m - 1, nv);
      for (int32_t q = 1; q < m; ++q) yrhs.row(q - 1) = class_rhs.row(members[c][q]);
      CRIRL_ASSIGN_OR_RETURN(const Matrix yc, BlockSolve(block, std::move(yrhs), class_poll(m)));
      for (int32_t q = 1; q < m; ++q) y.row(members[c][q]) = yc.row(q - 1);
    }
  }
  Matrix().swap(class_rhs);
  out.mu_.resize(n, f);
  out.mu_.setFromTriplets(mu_trip.begin(), mu_trip.end());
  out.mu_.makeCompressed();
  if (nv > 0) {
    const double vmax = v.cwiseAbs().maxCoeff();
    s.solve_residual =
        vmax > 0.0 ? (IdentityMinusTransposeTimes(t, y) - v).cwiseAbs().maxCoeff() / vmax : 0.0;
  }
  // The largest input: free it before the QR (assigning an empty matrix
  // would keep Eigen's storage allocated).
  RowSparseMatrix().swap(t);

  // Complement = [orth(Y - Mu Mu^T Y), Mu]: the mu_c have disjoint supports,
  // so after normalisation they are already orthonormal.
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.45, "complement"}));
  int32_t qy = 0;
  if (nv > 0) {
    Matrix gen = f > 0 ? Matrix(y - out.mu_ * (out.mu_.transpose() * y)) : std::move(y);
    for (Eigen::Index j = 0; j < gen.cols(); ++j) {
      const double norm = gen.col(j).norm();
      if (norm > 0.0) gen.col(j) /= norm;
    }
    // Blocked (core/linalg/pivoted_qr.h): the same pivoting and rank rule
    // as Eigen's ColPivHouseholderQR with setThreshold.
    PivotedQr qr = BlockedPivotedQr(std::move(gen));
    qy = static_cast<int32_t>(qr.Rank(options.complement_tolerance));
    if (options.form_complement_basis) {
      out.q_ = ThinHouseholderQ(qr.packed, qr.tau, qy);
    } else {
      out.q_ = Matrix(n, 0);
      out.reflectors_ = std::move(qr.packed);
      out.tau_ = qr.tau.head(qy);
    }
  } else {
    out.q_ = Matrix(n, 0);
  }
  out.num_reflectors_ = options.form_complement_basis ? 0 : qy;
  if (ordered) {
    // Back from the relabelling: row p is pair banded_order[p].
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> back(n);
    for (int32_t p = 0; p < n; ++p) back.indices()[p] = static_cast<int>(banded_order[p]);
    if (out.q_.cols() > 0) out.q_ = back * out.q_;
    if (f > 0) {
      out.mu_ = back * out.mu_;
      out.mu_.makeCompressed();
    }
    if (out.num_reflectors_ > 0) out.back_ = std::move(back);
  }
  s.complement_dimension = qy + f;
  s.dimension = n - s.complement_dimension;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

// Q_y = B H_0 ... H_{r'-1} [I; 0] with B the relabelling (identity when
// none) when Q_y is kept as its reflectors.
Matrix EcoRProjector::ReflectedTransposeTimes(ConstMatrixRef y) const {
  Matrix w = back_.size() > 0 ? Matrix(back_.transpose() * y) : Matrix(y);
  auto h = Eigen::householderSequence(reflectors_, tau_);
  h.setLength(num_reflectors_);
  w.applyOnTheLeft(h.adjoint());
  return w;
}

Matrix EcoRProjector::ComplementTransposeTimes(ConstMatrixRef y) const {
  const Eigen::Index qy = q_.cols() + num_reflectors_;
  Matrix out(qy + mu_.cols(), y.cols());
  if (num_reflectors_ > 0) {
    out.topRows(qy) = ReflectedTransposeTimes(y).topRows(qy);
  } else {
    out.topRows(qy) = q_.transpose() * y;
  }
  out.bottomRows(mu_.cols()) = mu_.transpose() * y;
  return out;
}

Matrix EcoRProjector::ComplementTransposeTimes(const SparseMatrix& y) const {
  const Eigen::Index qy = q_.cols() + num_reflectors_;
  Matrix out(qy + mu_.cols(), y.cols());
  if (num_reflectors_ > 0) {
    out.topRows(qy) = ReflectedTransposeTimes(Matrix(y)).topRows(qy);
  } else {
    out.topRows(qy) = (y.transpose() * q_).transpose();
  }
  out.bottomRows(mu_.cols()) = Matrix(SparseMatrix(mu_.transpose() * y));
  return out;
}

Matrix EcoRProjector::Apply(ConstMatrixRef y) const {
  Matrix out;
  if (num_reflectors_ > 0) {
    // (I - Q_y Q_y^T) y = B H [0; (H^T B^T y) below row r'].
    Matrix w = ReflectedTransposeTimes(y);
    w.topRows(num_reflectors_).setZero();
    auto h = Eigen::householderSequence(reflectors_, tau_);
    h.setLength(num_reflectors_);
    w.applyOnTheLeft(h);
    out = back_.size() > 0 ? Matrix(back_ * w) : std::move(w);
  } else {
    out = y - q_ * (q_.transpose() * y);
  }
  if (mu_.cols() > 0) out -= mu_ * (mu_.transpose() * y);
  return out;
}

}  // namespace crirl
