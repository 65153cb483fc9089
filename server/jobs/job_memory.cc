#include "server/jobs/job_memory.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/continuous/knn_reward.h"
#include "core/crirl.h"
#include "core/continuous/continuous_crirl.h"

namespace crirl::jobs {
namespace {

constexpr double kDouble = 8.0;
// Core's defaults (CrIrlOptions::max_dense_pairs,
// max_cached_hessian_doubles): the core refuses more dense pairs itself
// right after the occupancy phase, and caches M_e only up to this size.
constexpr double kMaxDensePairs = kDefaultMaxDensePairs;
constexpr double kMaxCachedHessianDoubles = double(kDefaultMaxCachedHessianDoubles);

std::string Dims(double a, double b) { return absl::StrFormat("%.0f x %.0f", a, b); }

}  // namespace

const JobMemoryTerm& JobMemoryEstimate::Largest() const {
  return *std::max_element(terms.begin(), terms.end(),
                           [](const JobMemoryTerm& a, const JobMemoryTerm& b) {
                             return a.bytes < b.bytes;
                           });
}

std::string FormatBytes(double bytes) {
  if (bytes >= double(int64_t{1} << 30)) return absl::StrFormat("%.1f GiB", bytes / (1 << 30));
  if (bytes >= double(1 << 20)) return absl::StrFormat("%.1f MiB", bytes / (1 << 20));
  return absl::StrFormat("%.0f KiB", std::ceil(bytes / 1024));
}

namespace {

// One solve's working set (the terms above).
JobMemoryEstimate EstimateSolveMemory(const v1::DatasetInfo& dataset, const v1::JobSpec& spec) {
  JobMemoryEstimate e;
  auto add = [&](std::string field, std::string what, double bytes) {
    e.terms.push_back({std::move(field), std::move(what), bytes});
    e.total_bytes += bytes;
  };
  const v1::DatasetHeader& h = dataset.header();
  const double n = std::max<double>(1, dataset.num_steps());
  const double episodes = std::max<double>(1, dataset.num_episodes());
  // The stored blob, the parsed content and the core's dataset.
  add("dataset", absl::StrCat("dataset copies: 3 x ", dataset.size_bytes(), " bytes"),
      3.0 * std::max<double>(0, dataset.size_bytes()));

  if (h.has_continuous()) {
    const double ds = std::max(1, h.continuous().state_dim());
    const double da = std::max(1, h.continuous().action_dim());
    const bool rbf = spec.policy_case() == v1::JobSpec::kGaussianRbf;
    const bool diagonal = spec.gaussian_linear().diagonal();
    // The RBF policy (eq. 5.8): k = centres_per_dim^state_dim (+ bias)
    // parameters, 0 = the core's default per dimension.
    const double per_dim = spec.gaussian_rbf().centres_per_dim() > 0
                               ? spec.gaussian_rbf().centres_per_dim()
                               : RbfPolicyOptions().centres_per_dim;
    const double p = rbf ? std::pow(per_dim, ds) + (spec.gaussian_rbf().bias() ? 1 : 0)
                         : (diagonal ? std::min(ds, da) : ds * da);
    if (rbf) {
      // phi(s_j) for every sample, built for the fit, the scores, the
      // densities and the Hessian terms (at most 2 alive), and the centres.
      add("spec.gaussian_rbf.centres_per_dim",
          absl::StrCat("RBF feature matrix (samples x features): 2 x ", Dims(n, p),
                       " doubles, plus ", Dims(p, ds), " centres"),
          (2 * n * p + p * ds) * kDouble);
    }
    add("header.continuous.action_dim",
        absl::StrCat("policy covariance and its factors: 4 x ", Dims(da, da), " doubles"),
        4 * da * da * kDouble);
    add("header.continuous.state_dim",
        absl::StrCat(rbf ? "policy parameters (RBF weights): " : "policy parameters (Gaussian gain): ", Dims(p, p),
                     " doubles for the fit and the Hessian, 4 copies"),
        4 * p * p * kDouble);
    add("dataset.num_steps",
        absl::StrCat("samples x parameters (scores, ECO-Q/ECO-R range): 4 x ", Dims(n, p),
                     " doubles"),
        4 * n * p * kDouble);
    add("dataset.num_episodes",
        absl::StrCat("per-episode Hessian terms: ", episodes, " x ", Dims(p, p), " doubles"),
        episodes * p * p * kDouble);
    const bool dense = spec.criterion() == v1::CRITERION_TR_HEU ||
                       spec.solver() == v1::SOLVER_PATH_DENSE;
    if (!dense) {
      // The reduced path's value estimate and ECO-R projector: the averaging
      // operator T (n x value_neighbors in CSR, 12 bytes an entry), the
      // transient block A_TT^T (up to n x (value_neighbors + 1)) and its
      // sparse LU, plus the kNN and SCC arrays, counted in copies of
      // n x (value_neighbors + 1) entries of 12 bytes.
      // - 1D state: T is banded, built in the projector's sorted order, and
      //   KLU factorises it with little fill: 4 copies. Fitted to the peak
      //   RSS of bench/continuous_scaling_bench (41 / 463 / 4611 MiB above
      //   the process's own at 1e5 / 1e6 / 1e7 samples) and of a whole job
      //   (tests/server/jobs/job_memory_test.cc: +65 MiB at 1e5 before the
      //   held-out diagnostic and the scaled-kNN default, +70-71 MiB since,
      //   when 3.5 copies gave a ratio of 0.996-1.00; 4.5 copies would put
      //   1e7 samples above 1.5x the bench's 4611 MiB).
      // - 2D state and more: the kNN graph over (s, a) is no band, the LU
      //   fills in, and the peak grows a little faster than n. Measured
      //   whole jobs (job_memory_test.cc) on 2D LQG, linear policy: +59 /
      //   +229 / +744 MiB at 3e4 / 1e5 / 3e5 samples, 2.0 -> 2.5 kB a
      //   sample; 2D state with a scalar action +207 MiB and RBF +298 MiB
      //   at 1e5. 1.15 log2(n) copies (at least 4) bound them by 1.2-1.3x.
      const double kv = ContinuousCrIrlOptions().value_neighbors;
      const double copies = ds == 1 ? 4.0 : std::max(4.0, 1.15 * std::log2(n));
      add("dataset.num_steps",
          absl::StrFormat("value-estimate operator and ECO-R projector LU: %.1f x %s entries "
                          "of 12 bytes",
                          copies, Dims(n, kv + 1)),
          copies * n * (kv + 1) * 12);
    }
    const double k = std::max({kDefaultKnnNeighbors, spec.knn().neighbors(),
                               spec.knn().penalty_neighbors(), kDefaultKnnPenaltyNeighbors});
    add("spec.knn.neighbors",
        absl::StrCat("k-NN index and neighbour lists: ", Dims(n, ds + da + 3 * k), " doubles"),
        n * (ds + da + 3 * k) * kDouble);
    return e;
  }

  const double s = std::max(1, h.finite().num_states());
  const double a = std::max(1, h.finite().num_actions());
  const bool tabular = h.finite().state_features_size() == 0;
  const double f = tabular ? s : std::max(1, h.finite().state_features(0).values_size());
  add(tabular ? "header.finite.num_states" : "header.finite.state_features",
      absl::StrCat(tabular ? "tabular policy features (identity): " : "policy features: ",
                   Dims(s, f), " doubles, 2 copies"),
      2 * s * f * kDouble);
  add("header.finite.num_actions",
      absl::StrCat("policy and reward tables (num_states x num_actions): 4 x ", Dims(s, a),
                   " doubles"),
      4 * s * a * kDouble);
  const double params = a * f;
  add("header.finite.num_states",
      absl::StrCat("policy parameters (num_actions x features) for behavioural cloning: 16 x ",
                   params, " doubles"),
      16 * params * kDouble);
  // Visited pairs and the parameters active on them.
  const double pairs = std::min(n, s * a);
  const double k = a * std::min(f, tabular ? std::min(s, n) : f);
  add("dataset.num_steps",
      absl::StrCat("scores over visited pairs: ", Dims(pairs, k), " doubles, plus ", pairs,
                   " x ", Dims(a, a), " action Hessians"),
      pairs * (k + a * a + a) * kDouble);
  const bool dense = spec.criterion() == v1::CRITERION_TR_HEU ||
                     spec.solver() == v1::SOLVER_PATH_DENSE;
  if (dense) {
    const double d = std::min(pairs, kMaxDensePairs);
    add("spec.solver",
        absl::StrCat("dense ECO-Q/ECO-R bases: 6 x ", Dims(d, d), " doubles"), 6 * d * d * kDouble);
  } else {
    const double r = std::min(pairs, k);
    add("spec.solver",
        absl::StrCat("reduced ECO-R projector: 4 x ", Dims(pairs, r), " doubles"),
        4 * pairs * r * kDouble);
  }
  const double hk = std::min(k, pairs * a);
  add("dataset.num_episodes",
      absl::StrCat("Hessian estimator: 6 x ", Dims(hk, hk), " doubles plus the per-episode cache"),
      (6 * hk * hk + std::min(episodes * hk * hk, kMaxCachedHessianDoubles)) * kDouble);
  return e;
}

}  // namespace

JobMemoryEstimate EstimateJobMemory(const v1::DatasetInfo& dataset, const v1::JobSpec& spec,
                                    int32_t bootstrap_threads) {
  JobMemoryEstimate e = EstimateSolveMemory(dataset, spec);
  const double replicates = std::max(0, spec.bootstrap_replicates());
  if (replicates <= 0) return e;
  // The bootstrap (core/steps/bootstrap.h): the full solve's working set is
  // freed before the replicates start, but up to `threads` replicate solves
  // of the same size run at once, each on its own copy of the dataset (one
  // more per thread; the replicate is a resample of the same size), and
  // every replicate's reward over the full-data points is kept until the
  // quantiles (twice: per replicate and regrouped per point).
  const double threads = std::clamp<double>(bootstrap_threads, 1, replicates);
  const double solve_bytes = e.total_bytes;
  const double points = dataset.header().has_continuous()
                            ? std::max<double>(1, dataset.num_steps())
                            : std::min<double>(std::max<double>(1, dataset.num_steps()),
                                               std::max(1.0, double(dataset.header().finite().num_states())) *
                                                   std::max(1.0, double(dataset.header().finite().num_actions())));
  // A continuous replicate skips the held-out diagnostic and keeps no
  // full-data result: measured at 1e5 1D LQG samples (job_memory_test.cc,
  // Linear1DBootstrap, 4 replicates on 2 threads), the second replicate
  // thread adds +49 MiB where the plain job peaks at +66.5 MiB and its
  // estimate is 76.6 MiB, so 0.65 of the estimate per extra thread (1.0
  // counted 1.44-1.52x the measured peak). Finite replicates stay at the
  // whole solve's estimate (not measured; they are small).
  const double replicate_share = dataset.header().has_continuous() ? 0.65 : 1.0;
  const double extra_solves = (threads - 1) * replicate_share * solve_bytes +
                              threads * std::max<double>(0, dataset.size_bytes());
  const double rewards = 2 * replicates * points * kDouble;
  e.terms.push_back({"spec.bootstrap_replicates",
                     absl::StrFormat("bootstrap: %.0f replicate solves at once (%.0f more, "
                                     "with a dataset copy each) and %.0f replicates x %.0f "
                                     "rewards, 2 copies",
                                     threads, threads - 1, replicates, points),
                     extra_solves + rewards});
  e.total_bytes += extra_solves + rewards;
  return e;
}

absl::Status CheckBootstrapReplicates(const v1::JobSpec& spec, int32_t max_replicates) {
  if (!spec.has_bootstrap_replicates() || spec.bootstrap_replicates() <= max_replicates) {
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "spec.bootstrap_replicates: ", spec.bootstrap_replicates(),
      " exceeds the server's limit of ", max_replicates, " (--max-bootstrap-replicates)"));
}

absl::Status CheckJobShape(const v1::DatasetInfo& dataset, const v1::JobSpec& spec) {
  if (spec.policy_case() != v1::JobSpec::kGaussianRbf || !dataset.header().has_continuous()) {
    return absl::OkStatus();
  }
  const RbfPolicyOptions defaults;
  const double per_dim = spec.gaussian_rbf().centres_per_dim() > 0
                             ? spec.gaussian_rbf().centres_per_dim()
                             : defaults.centres_per_dim;
  const int ds = std::max(1, dataset.header().continuous().state_dim());
  const double centres = std::pow(per_dim, ds);
  if (centres <= static_cast<double>(defaults.max_centres)) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrFormat(
      "spec.gaussian_rbf.centres_per_dim: %.0f per dimension over state_dim = %d is %.3g "
      "centres, more than the %d the RBF policy allows (eq. 5.8: centres_per_dim^state_dim)",
      per_dim, ds, centres, defaults.max_centres));
}

absl::Status CheckJobMemory(const JobMemoryEstimate& estimate, int64_t limit_bytes) {
  if (limit_bytes <= 0 || estimate.total_bytes <= double(limit_bytes)) return absl::OkStatus();
  const JobMemoryTerm& big = estimate.Largest();
  return absl::ResourceExhaustedError(absl::StrCat(
      big.field, ": the job would need about ", FormatBytes(estimate.total_bytes),
      " of memory, more than the server's limit of ", FormatBytes(double(limit_bytes)),
      " (--max_job_memory_mb); the largest part is ", big.what, " = ", FormatBytes(big.bytes),
      ". Use a smaller domain or fewer samples, or ask the operator to raise the limit"));
}

}  // namespace crirl::jobs
