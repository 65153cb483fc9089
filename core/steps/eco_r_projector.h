// The ECO-R space without an |D| x |D| basis: the orthogonal projector P onto
// span(Psi) = A null(G^T W) (thesis 4.4, Alg. 4.1 steps 3-5), held through a
// small basis Q of its orthogonal complement, P y = y - Q Q^T y
// (docs/algorithm.md, "Reduced solver", which gives the derivation).
//
// span(Psi)^perp = { y : A^T y in range(W G) }. With U = orth(W G) (|D| x r):
//   complement = A^{T+} (range(U) cap range(A^T)) + null(A^T).
// A = I - T with T >= 0 entrywise and row sums <= 1 in all three uses:
// model-free finite (T = pi_tilde of (4.14), block diagonal per state),
// model-based finite (T = gamma P_hat pi of (4.12), row sums <= gamma) and
// continuous (T = the state-neighbour averaging operator, row-stochastic).
// A is singular exactly on the closed classes of T whose rows sum to one
// (recurrent classes of the Markov chain T): null(A) is spanned by their
// absorption probabilities, null(A^T) by their stationary distributions.
// One sparse LU of A on the other ("transient") pairs and one per closed
// class give everything else. Cost O(nnz(LU) (r + f)) plus O(|D| (r + f)^2)
// for the orthonormalisation, f = number of closed classes.
#ifndef CRIRL_CORE_STEPS_ECO_R_PROJECTOR_H_
#define CRIRL_CORE_STEPS_ECO_R_PROJECTOR_H_

#include <cstdint>
#include <functional>
#include <span>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"

namespace crirl {

// The sparse LU behind the projector's solves. KLU (SuiteSparse, the
// default) is about twice as fast as UMFPACK on the transient blocks of the
// 1e5-1e6 sample kNN operators of continuous CR-IRL (they have almost no
// fill), and UMFPACK several times faster than Eigen's SparseLU; all three
// are exact LUs with partial pivoting and give the same projector to
// round-off (tests/core/steps/eco_r_projector_test.cc). Eigen's is the reference.
// Closed classes of at most 128 pairs use a dense LU whatever the backend.
enum class SparseLuBackend { kKlu, kUmfpack, kEigen };

struct EcoRProjectorOptions {
  // A closed class of T counts as stochastic (A singular on it) when every
  // row sum is within this of 1. Near-deterministic experts put rows at
  // 1 - pi(unvisited action); the rule is reported in the summary.
  double closed_class_tolerance = 1e-6;
  // Principal-angle cosines between range(U) and null(A) above this mark a
  // direction of range(U) that is not in range(A^T) (dropped).
  double intersection_tolerance = 1e-8;
  // Column-pivoted QR of the (column-normalised) complement generators:
  // pivots below this relative to the largest are dependent.
  double complement_tolerance = 1e-10;
  // Entries of T = I - A at or below this are treated as zero (see .cc).
  double prune_tolerance = 1e-13;
  SparseLuBackend sparse_lu = SparseLuBackend::kKlu;
  // Form the complement's dense basis Q_y (|D| x r') from its QR's
  // reflectors (true), or keep the reflectors and apply them in Apply and
  // ComplementTransposeTimes (false). Forming Q_y costs about as much as
  // applying the reflectors to r' / 2 vectors, so a caller that projects a
  // few (tr-proj projects one: the finite solver sets false for it) saves
  // it. The same projector to round-off.
  bool form_complement_basis = true;
  // Use CreateFromTransition's banded_order when one is given (false: ignore
  // it, the reference path: index order, KLU's BTF + AMD).
  bool use_banded_order = true;
  // Test seam: when set, called on the factorisation's own thread right
  // before the transient block's LU starts (only when a progress callback is
  // given: that is when the LU runs on its own thread). Tests block here to
  // cancel while the factorisation is running. Not validated, not copied to
  // the summary; leave empty in production.
  std::function<void()> before_transient_factorization;
  absl::Status Validate() const;
};

struct EcoRProjectorSummary {
  int32_t num_pairs = 0;
  int32_t score_rank = 0;            // r = columns of U
  int32_t num_classes = 0;           // strongly connected components of T
  int32_t num_closed_classes = 0;    // f: stochastic closed classes
  int32_t num_transient_pairs = 0;
  int32_t intersection_dropped = 0;  // directions of range(U) outside range(A^T)
  int32_t complement_dimension = 0;  // q = rank of the generators
  int32_t dimension = 0;             // |D| - q = dim span(Psi)
  double closed_class_tolerance = 0.0;
  int32_t pruned_entries = 0;  // entries of T dropped by prune_tolerance
  // max over closed classes of |1 - row sum| (how exact the singular blocks are)
  double max_closed_row_deficit = 0.0;
  // min over non-closed pairs' classes of (1 - max row sum in the class):
  // how far the nearest invertible block is from singular.
  double min_transient_row_deficit = 0.0;
  // ||A^T Y - V||_max / ||V||_max of the sparse solves.
  double solve_residual = 0.0;
  // The transient block was factorised by KLU in the caller's banded_order.
  bool given_order = false;
  double seconds = 0.0;
};

class EcoRProjector {
 public:
  // `op` is A (|D| x |D|), `score_range` an orthonormal basis U of range(W G)
  // (see ScoreRange in core/steps/eco_q.h). InvalidArgument on size mismatch or when
  // T = I - A has negative entries or row sums above 1; Internal when a sparse
  // factorisation fails. `progress` (phase "eco_r") is polled between the
  // steps, the per-class factorisations and solves, and every 20 ms while the
  // transient block's sparse LU and its solves run (on a thread of their own,
  // core/base/abandonable_call.h, when `progress` is set); CancelledError as soon as
  // it asks to stop. A cancel during that LU returns at once: the abandoned
  // thread keeps a core busy until the factorisation ends and then frees it.
  static absl::StatusOr<EcoRProjector> Create(const SparseMatrix& op, ConstMatrixRef score_range,
                                              const EcoRProjectorOptions& options = {},
                                              const ProgressCallback& progress = {});

  // The same projector from T = I - A itself, in rows (continuous CR-IRL's
  // averaging operator is T), taken by rvalue so that the caller moves it in:
  // it is pruned in place and the transient block is read off its rows, with
  // no copy of A. (Eigen 3.4's SparseMatrix has no move constructor: a
  // by-value parameter would copy all of it; this swaps.) Same errors as
  // Create.
  //
  // `banded_order` (optional): a permutation of the pairs along which T is
  // local, e.g. the samples sorted by a 1D state, so that T in that order is
  // (nearly) banded. The projector then works on T relabelled in that order
  // (memory-local graph search and blocks; Q and Mu come back in the
  // caller's order), and KLU factorises the transient block as given (no
  // block triangular form, no AMD: on a banded block neither saves fill,
  // and both cost more than the factorisation's own pivoting); UMFPACK and
  // Eigen still order it themselves. Each closed class keeps its pairs in
  // index order, so only the transient LU's pivots change: the same
  // projector to round-off (amplified by A_TT's condition number, as
  // between any two exact LUs). InvalidArgument when it is not a
  // permutation of 0..|D|-1; EcoRProjectorOptions::use_banded_order = false
  // ignores it.
  static absl::StatusOr<EcoRProjector> CreateFromTransition(
      RowSparseMatrix&& transition, ConstMatrixRef score_range,
      const EcoRProjectorOptions& options = {}, const ProgressCallback& progress = {},
      std::span<const uint32_t> banded_order = {});

  // CreateFromTransition with T already in banded_order: row and column p of
  // `banded_transition` are pair banded_order[p], i.e. it is P^T T P, the
  // matrix CreateFromTransition relabels T into (continuous CR-IRL builds
  // its 1D averaging operator so and skips that pass and its copy). The same
  // projector, in the caller's pair order; errors name pairs in that order.
  // With use_banded_order = false it is relabelled back to pair order first
  // (the reference path). InvalidArgument as CreateFromTransition, also when
  // banded_order is empty.
  static absl::StatusOr<EcoRProjector> CreateFromBandedTransition(
      RowSparseMatrix&& banded_transition, std::span<const uint32_t> banded_order,
      ConstMatrixRef score_range, const EcoRProjectorOptions& options = {},
      const ProgressCallback& progress = {});

  // P y (columns of y projected onto span(Psi)).
  Matrix Apply(ConstMatrixRef y) const;
  // Q^T y for the orthonormal basis Q = [Q_y, Mu] of span(Psi)^perp
  // (q x p): Q_y dense (|D| x r'), Mu the normalised stationary
  // distributions of the closed classes, sparse with disjoint supports.
  Matrix ComplementTransposeTimes(ConstMatrixRef y) const;
  Matrix ComplementTransposeTimes(const SparseMatrix& y) const;
  int32_t num_pairs() const { return summary_.num_pairs; }
  int32_t dimension() const { return summary_.dimension; }
  const EcoRProjectorSummary& summary() const { return summary_; }

 private:
  EcoRProjector() = default;
  // `t` is in pair order, or in banded_order when `relabelled`.
  static absl::StatusOr<EcoRProjector> CreateWithBackend(RowSparseMatrix& t,
                                                         ConstMatrixRef score_range,
                                                         const EcoRProjectorOptions& options,
                                                         const ProgressCallback& progress,
                                                         std::span<const uint32_t> banded_order,
                                                         bool relabelled);
  template <class Lu>
  static absl::StatusOr<EcoRProjector> CreateWith(RowSparseMatrix& t, ConstMatrixRef score_range,
                                                  const EcoRProjectorOptions& options,
                                                  const ProgressCallback& progress,
                                                  std::span<const uint32_t> banded_order,
                                                  bool relabelled);
  // Q_y^T y with Q_y kept as reflectors: the first r' rows of H^T B^T y.
  Matrix ReflectedTransposeTimes(ConstMatrixRef y) const;
  Matrix q_;         // |D| x r' (empty when kept as reflectors)
  // form_complement_basis = false: Q_y = B H_0 ... H_{r'-1} [I; 0], the
  // reflectors packed below the diagonal of reflectors_ (its QR's layout),
  // tau_ their coefficients, B = back_ the relabelling (empty: none).
  Matrix reflectors_;
  Vector tau_;
  Eigen::Index num_reflectors_ = 0;
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> back_;
  SparseMatrix mu_;  // |D| x f
  EcoRProjectorSummary summary_;
};

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_ECO_R_PROJECTOR_H_
