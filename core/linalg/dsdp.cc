#include "core/linalg/dsdp.h"

#include <chrono>
#include <deque>
#include <vector>

#include "absl/base/attributes.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "core/base/status_macros.h"

namespace crirl {
namespace {

std::string DsdpCall(int code, const char* what) {
  return absl::StrCat("DSDP ", what, " returned error code ", code);
}

#define CRIRL_DSDP_CALL(expr)                                               \
  do {                                                                      \
    const int crirl_dsdp_code_ = (expr);                                    \
    if (crirl_dsdp_code_ != 0) {                                            \
      return absl::InternalError(DsdpCall(crirl_dsdp_code_, #expr));        \
    }                                                                       \
  } while (false)

// Owns one DSDP instance and every array handed to it: DSDP keeps pointers
// to the data, so the arrays must outlive the solver. DSDPDestroy runs in the
// destructor body, before the members are freed.
class DsdpProblem {
 public:
  DsdpProblem() = default;
  DsdpProblem(const DsdpProblem&) = delete;
  DsdpProblem& operator=(const DsdpProblem&) = delete;
  ~DsdpProblem() {
    if (dsdp_ != nullptr) DSDPDestroy(dsdp_);
  }

  absl::Status Create(int num_vars, int num_blocks) {
    CRIRL_DSDP_CALL(DSDPCreate(num_vars, &dsdp_));
    CRIRL_DSDP_CALL(DSDPCreateSDPCone(dsdp_, num_blocks, &cone_));
    return absl::OkStatus();
  }
  DSDP dsdp() const { return dsdp_; }
  SDPCone cone() const { return cone_; }

  // Storage that lives as long as the solver.
  std::vector<double>& NewDoubles(size_t n) {
    doubles_.emplace_back(n, 0.0);
    return doubles_.back();
  }
  std::vector<int>& NewInts(size_t n) {
    ints_.emplace_back(n, 0);
    return ints_.back();
  }

 private:
  // deque: growing it never moves the arrays DSDP already points into.
  std::deque<std::vector<double>> doubles_;
  std::deque<std::vector<int>> ints_;
  DSDP dsdp_ = nullptr;
  SDPCone cone_ = nullptr;
};

int MonitorDsdp(DSDP dsdp, void* context) {
  auto* run = static_cast<DsdpRun*>(context);
  int iteration = 0;
  DSDPGetIts(dsdp, &iteration);
  run->iteration.store(iteration);
  if (run->abandoned.load()) DSDPSetConvergenceFlag(dsdp, DSDP_USER_TERMINATION);
  return 0;
}

}  // namespace

std::string TerminationText(DSDPTerminationReason reason) {
  switch (reason) {
    case DSDP_CONVERGED: return "converged";
    case DSDP_INFEASIBLE_START: return "infeasible start";
    case DSDP_SMALL_STEPS: return "short steps (numerical difficulties)";
    case DSDP_INDEFINITE_SCHUR_MATRIX: return "indefinite Schur matrix";
    case DSDP_MAX_IT: return "maximum iterations";
    case DSDP_NUMERICAL_ERROR: return "numerical error";
    case DSDP_UPPERBOUND: return "objective bound reached";
    case DSDP_USER_TERMINATION: return "user termination";
    case CONTINUE_ITERATING: return "not finished";
  }
  return "unknown stop reason";
}

std::string SolutionTypeText(DSDPSolutionType type) {
  switch (type) {
    case DSDP_PDFEASIBLE: return "primal and dual feasible";
    case DSDP_UNBOUNDED: return "weights problem unbounded";
    case DSDP_INFEASIBLE: return "weights problem infeasible";
    case DSDP_PDUNKNOWN: return "feasibility unknown";
  }
  return "unknown solution type";
}

absl::Status DsdpRun::Run() {
  if (before_solve) before_solve();
  const int64_t r = reduced_map.cols();
  const int64_t packed = n * (n + 1) / 2;
  // Variables y = (z_1..z_r [, t]); DSDP maximizes b^T y s.t. C - sum y A >= 0.
  const int num_vars = static_cast<int>(r + (me_opt ? 1 : 0));
  const int num_blocks = me_opt ? 3 : 2;
  // DSDP keeps process-wide state; the job server runs several workers, so
  // solves are serialised here. It guards a third-party library's globals,
  // not ours. Declared before `problem` so it is released after DSDPDestroy.
  ABSL_CONST_INIT static absl::Mutex dsdp_mutex(absl::kConstInit);
  absl::MutexLock dsdp_lock(&dsdp_mutex);
  DsdpProblem problem;
  CRIRL_RETURN_IF_ERROR(problem.Create(num_vars, num_blocks));
  DSDP dsdp = problem.dsdp();
  SDPCone cone = problem.cone();
  const int lmi = 0, ball = 1, bound = 2;
  const int t_var = static_cast<int>(r + 1);
  CRIRL_DSDP_CALL(SDPConeSetBlockSize(cone, lmi, static_cast<int>(n)));
  CRIRL_DSDP_CALL(SDPConeSetBlockSize(cone, ball, static_cast<int>(r + 1)));
  // Block 0: tr-opt  -eps I - sum z_j A_j >= 0;  me-opt  t I - sum z_j A_j >= 0.
  if (!me_opt && eps > 0.0) {
    CRIRL_DSDP_CALL(SDPConeSetIdentity(cone, lmi, 0, static_cast<int>(n), -eps));
  }
  for (int64_t j = 0; j < r; ++j) {
    std::vector<double>& values = problem.NewDoubles(packed);
    double trace = 0.0;
    for (int64_t a = 0; a < n; ++a) {
      for (int64_t b = 0; b < a; ++b) {
        values[PackedIndex(a, b)] = reduced_map(PackedIndex(a, b), j) / kSqrt2;
      }
      values[PackedIndex(a, a)] = reduced_map(PackedIndex(a, a), j);
      trace += values[PackedIndex(a, a)];
    }
    CRIRL_DSDP_CALL(SDPConeSetADenseVecMat(cone, lmi, static_cast<int>(j + 1),
                                           static_cast<int>(n), 1.0, values.data(),
                                           static_cast<int>(packed)));
    if (!me_opt && trace != 0.0) {
      CRIRL_DSDP_CALL(DSDPSetDualObjective(dsdp, static_cast<int>(j + 1), -trace));
    }
  }
  if (me_opt) {
    CRIRL_DSDP_CALL(SDPConeSetIdentity(cone, lmi, t_var, static_cast<int>(n), -1.0));
    CRIRL_DSDP_CALL(DSDPSetDualObjective(dsdp, t_var, -1.0));
    // Block 2: -eps - t >= 0.
    CRIRL_DSDP_CALL(SDPConeSetBlockSize(cone, bound, 1));
    if (eps > 0.0) CRIRL_DSDP_CALL(SDPConeSetIdentity(cone, bound, 0, 1, -eps));
    CRIRL_DSDP_CALL(SDPConeSetIdentity(cone, bound, t_var, 1, 1.0));
  }
  // Block 1: [[1, z^T], [z, I]] >= 0, i.e. ||z|| <= 1 (= ||w||).
  CRIRL_DSDP_CALL(SDPConeSetIdentity(cone, ball, 0, static_cast<int>(r + 1), 1.0));
  for (int64_t j = 0; j < r; ++j) {
    std::vector<int>& index = problem.NewInts(1);
    std::vector<double>& value = problem.NewDoubles(1);
    index[0] = static_cast<int>(PackedIndex(j + 1, 0));
    value[0] = -1.0;
    CRIRL_DSDP_CALL(SDPConeSetASparseVecMat(cone, ball, static_cast<int>(j + 1),
                                            static_cast<int>(r + 1), 1.0, 0, index.data(),
                                            value.data(), 1));
  }
  CRIRL_DSDP_CALL(DSDPSetGapTolerance(dsdp, gap_tolerance));
  CRIRL_DSDP_CALL(DSDPSetMaxIts(dsdp, max_iterations));
  CRIRL_DSDP_CALL(DSDPSetMonitor(dsdp, MonitorDsdp, this));
  const auto setup_start = std::chrono::steady_clock::now();
  CRIRL_DSDP_CALL(DSDPSetup(dsdp));
  const auto solve_start = std::chrono::steady_clock::now();
  CRIRL_DSDP_CALL(DSDPSolve(dsdp));
  setup_seconds = std::chrono::duration<double>(solve_start - setup_start).count();
  solve_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - solve_start).count();

  CRIRL_DSDP_CALL(DSDPStopReason(dsdp, &reason));
  CRIRL_DSDP_CALL(DSDPGetSolutionType(dsdp, &type));
  CRIRL_DSDP_CALL(DSDPGetR(dsdp, &penalty));
  CRIRL_DSDP_CALL(DSDPGetIts(dsdp, &iterations));
  CRIRL_DSDP_CALL(DSDPGetDDObjective(dsdp, &dd));
  CRIRL_DSDP_CALL(DSDPGetPPObjective(dsdp, &pp));
  y.resize(num_vars);
  CRIRL_DSDP_CALL(DSDPGetY(dsdp, y.data(), num_vars));
  return absl::OkStatus();
}

}  // namespace crirl
