#include "core/continuous/knn_reward.h"
#include "core/continuous/knn_search.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "absl/base/call_once.h"
#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "core/base/abandonable_call.h"
#include "core/base/status_macros.h"

namespace crirl {
namespace {

constexpr int64_t kMaxSupport = int64_t{1} << 31;
constexpr size_t kThreadedBuildSupport = size_t{1} << 18;

// One squared distance, used by both search paths so that they see the same
// floating-point values.
inline double SquaredDistance(const double* x, const double* y, size_t dim) {
  double sum = 0.0;
  for (size_t d = 0; d < dim; ++d) {
    const double diff = x[d] - y[d];
    sum += diff * diff;
  }
  return sum;
}

inline bool Before(double d2a, uint32_t ia, double d2b, uint32_t ib) {
  return d2a < d2b || (d2a == d2b && ia < ib);
}

// Exhaustive k-NN, sorted by (d2, index).
size_t BruteForceSearch(const std::vector<double>& points, size_t dim, const double* query,
                        size_t k, uint32_t* idx, double* d2) {
  const size_t n = points.size() / dim;
  size_t count = 0;
  for (size_t i = 0; i < n; ++i) {
    const double d = SquaredDistance(query, points.data() + i * dim, dim);
    const uint32_t ui = static_cast<uint32_t>(i);
    if (count == k && !Before(d, ui, d2[count - 1], idx[count - 1])) continue;
    size_t j = count < k ? count++ : k - 1;
    for (; j > 0 && Before(d, ui, d2[j - 1], idx[j - 1]); --j) {
      idx[j] = idx[j - 1];
      d2[j] = d2[j - 1];
    }
    idx[j] = ui;
    d2[j] = d;
  }
  return count;
}

// The tree's k nearest with their distances recomputed from `points` and
// sorted by (d2, index): what BruteForceSearch returns, bit for bit.
size_t SearchSorted(const Searcher& tree, const std::vector<double>& points, size_t dim,
                    const double* query, size_t k, uint32_t* idx, double* d2) {
  const size_t found = tree.Search(query, k, idx, d2);
  for (size_t i = 0; i < found; ++i)
    d2[i] = SquaredDistance(query, points.data() + idx[i] * dim, dim);
  SortByDistanceThenIndex(found, idx, d2);
  return found;
}

absl::Status CheckPositive(double value, const char* field) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": ", value, " must be finite and > 0"));
  }
  return absl::OkStatus();
}

absl::Status CheckMatrix(ConstMatrixRef m, const char* field) {
  if (!m.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": contains NaN or infinite values"));
  }
  return absl::OkStatus();
}

}  // namespace

// ---------------------------------------------------------------------------

struct KnnRewardModel::Index {
  size_t dim = 0;                     // ds + da
  size_t k = 0;                       // min(k, n)
  size_t k_p = 0;                     // min(k_p, n); 0 without the penalty
  size_t k_query = 0;                 // neighbours fetched from the reward tree
  std::vector<double> reward_points;  // n x dim, (s / sigma_S, a / sigma_A)
  // The kd-tree over reward_points, built by Create when it needs it (the
  // penalty shares it) and otherwise at the first search (RewardTree):
  // a solve's own model is written out, not evaluated, so its tree would be
  // built for nothing.
  mutable std::unique_ptr<Searcher> reward_tree;
  mutable absl::once_flag reward_tree_once;
  const Searcher& RewardTree() const {
    absl::call_once(reward_tree_once, [this] {
      if (reward_tree == nullptr) reward_tree = MakeSearcher(reward_points, dim);
    });
    return *reward_tree;
  }
  // With the penalty: when sigma_S == sigma_A the penalty space is the reward
  // space times sigma_S / sigma_p, so the k_p nearest come from reward_tree
  // and d2_p = d2 * penalty_scale; otherwise a second tree over
  // (s, a) / sigma_p.
  bool penalty_shared = false;
  double penalty_scale = 1.0;
  std::vector<double> penalty_points;
  mutable std::unique_ptr<Searcher> penalty_tree;  // built by Prepare
  // The penalty's derived state, computed by Prepare (once; the first
  // evaluation, or a solve that evaluates its own model, asks for it): the
  // separate penalty tree, P_max, P at each support pair (with a separate
  // tree, so that EvaluateSupport skips the penalty searches) and a Z-order
  // of the support pairs (ZOrder, from the penalty space: the order in
  // which Prepare and EvaluateSupport search them; else empty). A model
  // written out without being evaluated (a job's, `crirl solve --model`'s)
  // never pays for them; every reader recomputes them anyway.
  mutable absl::Mutex prepare_mu;
  mutable bool prepared ABSL_GUARDED_BY(prepare_mu) = false;
  // Written by Prepare before `prepared` is set, read only after.
  mutable double penalty_normalizer = 0.0;
  mutable std::vector<double> support_density;
  mutable std::vector<uint32_t> support_order;
  // Returns at once when prepared; CancelledError when `progress` asks to
  // stop (nothing is kept: the next call starts again).
  absl::Status Prepare(const std::shared_ptr<const Index>& self,
                       const ProgressCallback& progress) const;
};

namespace {

// Per-batch scratch: no allocation per query.
struct Scratch {
  explicit Scratch(const KnnRewardModel::Index& index)
      : query(index.dim),
        penalty_query(index.dim),
        idx(std::max<size_t>(index.k_query, 1)),
        d2(idx.size()),
        penalty_idx(std::max<size_t>(index.k_p, 1)),
        penalty_d2(penalty_idx.size()) {}
  std::vector<double> query, penalty_query;
  std::vector<uint32_t> idx;
  std::vector<double> d2;
  std::vector<uint32_t> penalty_idx;
  std::vector<double> penalty_d2;
};

// (s * inv_s, a * inv_a) into out[0, ds + da). Templated so that rows of
// column-major matrices are read in place (an Eigen::Ref would copy them).
template <typename S, typename A>
void ScaleInto(const S& s, const A& a, double inv_s, double inv_a, double* out) {
  const Eigen::Index ds = s.size();
  for (Eigen::Index d = 0; d < ds; ++d) out[d] = s(d) * inv_s;
  for (Eigen::Index d = 0; d < a.size(); ++d) out[ds + d] = a(d) * inv_a;
}

// Kernel-weighted mean of the first k values (sorted, d2[0] minimal).
double KernelMean(const uint32_t* idx, const double* d2, size_t k, const Vector& values) {
  const double d0 = d2[0];
  double num = 0.0, den = 0.0;
  for (size_t i = 0; i < k; ++i) {
    const double w = std::exp(-0.5 * (d2[i] - d0));
    num += w * values(idx[i]);
    den += w;
  }
  return num / den;
}

}  // namespace

absl::Status KnnRewardOptions::Validate() const {
  if (num_neighbors < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_neighbors: ", num_neighbors, " must be >= 1"));
  }
  CRIRL_RETURN_IF_ERROR(CheckPositive(state_bandwidth, "state_bandwidth"));
  CRIRL_RETURN_IF_ERROR(CheckPositive(action_bandwidth, "action_bandwidth"));
  if (!(penalty.alpha >= 0.0 && penalty.alpha <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("penalty.alpha: ", penalty.alpha, " is outside [0, 1]"));
  }
  CRIRL_RETURN_IF_ERROR(CheckPositive(penalty.bandwidth, "penalty.bandwidth"));
  if (penalty.num_neighbors < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("penalty.num_neighbors: ", penalty.num_neighbors, " must be >= 1"));
  }
  return absl::OkStatus();
}

absl::StatusOr<KnnRewardModel> KnnRewardModel::Create(Matrix support_states, Matrix support_actions,
                                                      Vector rewards,
                                                      const KnnRewardOptions& options,
                                                      const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const int64_t n = support_states.rows();
  if (n == 0 || support_states.cols() == 0) {
    return absl::InvalidArgumentError(absl::StrCat("support_states: ", n, " x ",
                                                   support_states.cols(),
                                                   ", expected at least one row and column"));
  }
  if (n >= kMaxSupport) {
    return absl::InvalidArgumentError(
        absl::StrCat("support_states: ", n, " rows, at most 2^31 - 1 supported"));
  }
  if (support_actions.rows() != n || support_actions.cols() == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("support_actions: ", support_actions.rows(), " x ", support_actions.cols(),
                     ", expected ", n, " rows (one per support state) and at least one column"));
  }
  if (rewards.size() != n) {
    return absl::InvalidArgumentError(absl::StrCat("rewards: size ", rewards.size(), ", expected ",
                                                   n, " (one per support pair)"));
  }
  CRIRL_RETURN_IF_ERROR(CheckMatrix(support_states, "support_states"));
  CRIRL_RETURN_IF_ERROR(CheckMatrix(support_actions, "support_actions"));
  CRIRL_RETURN_IF_ERROR(CheckMatrix(rewards, "rewards"));

  KnnRewardModel model;
  model.options_ = options;
  model.reward_min_ = rewards.minCoeff();
  model.reward_max_ = rewards.maxCoeff();

  auto index = std::make_shared<Index>();
  const size_t ds = static_cast<size_t>(support_states.cols());
  const size_t da = static_cast<size_t>(support_actions.cols());
  const size_t dim = ds + da;
  const size_t un = static_cast<size_t>(n);
  index->dim = dim;
  index->k = std::min<size_t>(static_cast<size_t>(options.num_neighbors), un);
  const bool penalty = options.penalty.enabled;
  index->k_p =
      penalty ? std::min<size_t>(static_cast<size_t>(options.penalty.num_neighbors), un) : 0;
  index->penalty_shared = penalty && options.state_bandwidth == options.action_bandwidth;
  index->k_query = index->penalty_shared ? std::max(index->k, index->k_p) : index->k;

  const double inv_s = 1.0 / options.state_bandwidth;
  const double inv_a = 1.0 / options.action_bandwidth;
  index->reward_points.resize(un * dim);
  for (size_t i = 0; i < un; ++i)
    ScaleInto(support_states.row(i), support_actions.row(i), inv_s, inv_a,
              index->reward_points.data() + i * dim);
  if (penalty) {
    const double inv_p = 1.0 / options.penalty.bandwidth;
    if (index->penalty_shared) {
      const double ratio = options.state_bandwidth * inv_p;
      index->penalty_scale = ratio * ratio;
    } else {
      index->penalty_points.resize(un * dim);
      for (size_t i = 0; i < un; ++i)
        ScaleInto(support_states.row(i), support_actions.row(i), inv_p, inv_p,
                  index->penalty_points.data() + i * dim);
    }
    // The trees and P_max: Prepare (at the first evaluation, or when asked).
    CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"extension", 0.4, "penalty index"}));
  }
  model.states_ = std::move(support_states);
  model.actions_ = std::move(support_actions);
  model.rewards_ = std::move(rewards);
  model.index_ = std::move(index);
  return model;
}

absl::Status KnnRewardModel::Index::Prepare(const std::shared_ptr<const Index>& self,
                                            const ProgressCallback& progress) const {
  absl::MutexLock lock(&prepare_mu);
  if (prepared || k_p == 0) return absl::OkStatus();
  const size_t un = reward_points.size() / dim;
  // A tree build cannot be polled inside (nanoflann; ~3 s at 1e7 samples):
  // with a callback and at least kThreadedBuildSupport points it runs on a
  // thread of its own while this one polls (core/base/abandonable_call.h);
  // the thread owns what it touches (`self`, the holder). Below, a build
  // takes well under 0.1 s (the 3 s above scale to ~80 ms at 2^18) and runs
  // inline: a thread would cost more than the wait it saves a cancel.
  const std::function<absl::Status()> poll_build =
      progress && un >= kThreadedBuildSupport ? std::function<absl::Status()>([&progress] {
        return ReportProgress(progress, {"extension", 0.4, "penalty index"});
      })
                                              : std::function<absl::Status()>();
  const Searcher* tree = nullptr;
  if (penalty_shared) {
    // The shared tree is the reward tree (built once, as RewardTree does).
    auto holder = std::make_shared<const Searcher*>(nullptr);
    CRIRL_RETURN_IF_ERROR(RunAbandonable(
        [self, holder] {
          *holder = &self->RewardTree();
          return absl::OkStatus();
        },
        poll_build));
    tree = *holder;
  } else {
    if (penalty_tree == nullptr) {
      auto holder = std::make_shared<std::unique_ptr<Searcher>>();
      CRIRL_RETURN_IF_ERROR(RunAbandonable(
          [self, holder] {
            *holder = MakeSearcher(self->penalty_points, self->dim);
            return absl::OkStatus();
          },
          poll_build));
      penalty_tree = std::move(*holder);
    }
    tree = penalty_tree.get();
  }
  // P_max = max_i sum over the k_p nearest of support pair i.
  const std::vector<double>& points = penalty_shared ? reward_points : penalty_points;
  std::vector<uint32_t> idx(k_p);
  std::vector<double> d2(k_p);
  double p_max = 0.0;
  std::vector<double> density(penalty_shared ? 0 : un);
  // In Z-order: consecutive searches share the tree's nodes (ZOrder).
  // The penalty space is the reward space scaled per axis, so this order
  // serves EvaluateSupport's reward-space searches as well.
  std::vector<uint32_t> order = ZOrder(points.data(), un, dim);
  for (size_t o = 0; o < un; ++o) {
    if (o % 4096 == 0) CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"extension", 0.5, ""}));
    const size_t i = order[o];
    const double* q = points.data() + i * dim;
    const size_t found = SearchSorted(*tree, points, dim, q, k_p, idx.data(), d2.data());
    double p = 0.0;
    for (size_t j = 0; j < found; ++j) p += std::exp(-0.5 * d2[j] * penalty_scale);
    p_max = std::max(p_max, p);
    if (!penalty_shared) density[i] = p;
  }
  penalty_normalizer = p_max;
  support_density = std::move(density);
  support_order = std::move(order);
  prepared = true;
  return absl::OkStatus();
}

absl::Status KnnRewardModel::Prepare(const ProgressCallback& progress) const {
  return index_->Prepare(index_, progress);
}

double KnnRewardModel::penalty_normalizer() const {
  if (!options_.penalty.enabled) return 0.0;
  // Without a callback nothing can stop it.
  (void)index_->Prepare(index_, {});
  return index_->penalty_normalizer;
}

absl::Status KnnRewardModel::CheckQuery(ConstMatrixRef states, ConstMatrixRef actions) const {
  if (states.cols() != state_dim()) {
    return absl::InvalidArgumentError(
        absl::StrCat("states: ", states.cols(), " columns, expected state_dim = ", state_dim()));
  }
  if (actions.cols() != action_dim()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "actions: ", actions.cols(), " columns, expected action_dim = ", action_dim()));
  }
  if (actions.rows() != states.rows()) {
    return absl::InvalidArgumentError(absl::StrCat("actions: ", actions.rows(), " rows, expected ",
                                                   states.rows(), " (one per state)"));
  }
  CRIRL_RETURN_IF_ERROR(CheckMatrix(states, "states"));
  CRIRL_RETURN_IF_ERROR(CheckMatrix(actions, "actions"));
  return absl::OkStatus();
}

namespace {

// The model's value from sorted neighbour lists: `idx/d2` in the reward space
// (index.k_query entries), `pidx/pd2` in the penalty space (index.k_p
// entries) when the penalty tree is separate.
// The penalised mix of 5.3.3 from Rhat and the density P.
// (The model's index is prepared: its penalty_normalizer is P_max.)
double Mix(const KnnRewardModel& model, const KnnRewardModel::Index& index, double r_hat,
           double p) {
  const double range = model.reward_max() - model.reward_min();
  const double r_bar =
      range > 0.0 ? std::clamp((r_hat - model.reward_min()) / range, 0.0, 1.0) : 0.0;
  const double p_bar = std::min(1.0, p / index.penalty_normalizer);
  const double alpha = model.options().penalty.alpha;
  return alpha * r_bar + (1.0 - alpha) * p_bar;
}

double Combine(const KnnRewardModel& model, const KnnRewardModel::Index& index, const uint32_t* idx,
               const double* d2, const double* pd2) {
  const double r_hat = KernelMean(idx, d2, index.k, model.rewards());
  if (index.k_p == 0) return r_hat;
  double p = 0.0;
  if (index.penalty_shared) {
    for (size_t i = 0; i < index.k_p; ++i) p += std::exp(-0.5 * d2[i] * index.penalty_scale);
  } else {
    // The expression Create uses for P (its penalty_scale is 1 here).
    for (size_t i = 0; i < index.k_p; ++i) p += std::exp(-0.5 * pd2[i] * index.penalty_scale);
  }
  return Mix(model, index, r_hat, p);
}

// Queries are searched in blocks, each in Z-order (ZOrder): the same
// answers as row by row, with the tree in cache. Small batches go in order.
constexpr Eigen::Index kQueryBlock = Eigen::Index{1} << 16;
constexpr Eigen::Index kMinOrderedBlock = 1024;

// The loop Evaluate and EvaluateBruteForce share: per query row, the
// k_query nearest scaled reward points (and, with a separate penalty space,
// the k_p nearest penalty points) from the trees or, when `brute_force`, by
// exhaustive search, then Combine.
Vector EvaluateRows(const KnnRewardModel& model, const KnnRewardModel::Index& index,
                    ConstMatrixRef states, ConstMatrixRef actions, bool brute_force) {
  const size_t dim = index.dim;
  auto search = [&](const Searcher* tree, const std::vector<double>& points, const double* q,
                    size_t k, uint32_t* idx, double* d2) {
    if (brute_force) {
      BruteForceSearch(points, dim, q, k, idx, d2);
    } else {
      SearchSorted(*tree, points, dim, q, k, idx, d2);
    }
  };
  const KnnRewardOptions& options = model.options();
  const double inv_s = 1.0 / options.state_bandwidth;
  const double inv_a = 1.0 / options.action_bandwidth;
  const double inv_p = 1.0 / options.penalty.bandwidth;
  const bool separate_penalty = index.k_p > 0 && !index.penalty_shared;
  const Searcher* reward_tree = brute_force ? nullptr : &index.RewardTree();
  Scratch scratch(index);
  const Eigen::Index m = states.rows();
  Vector out(m);
  std::vector<double> block_queries;
  std::vector<uint32_t> order;
  for (Eigen::Index start = 0; start < m; start += kQueryBlock) {
    const Eigen::Index len = std::min(kQueryBlock, m - start);
    const bool ordered = !brute_force && len >= kMinOrderedBlock;
    if (ordered) {
      block_queries.resize(static_cast<size_t>(len) * dim);
      for (Eigen::Index r = 0; r < len; ++r) {
        ScaleInto(states.row(start + r), actions.row(start + r), inv_s, inv_a,
                  block_queries.data() + r * dim);
      }
      order = ZOrder(block_queries.data(), static_cast<size_t>(len), dim);
    }
    for (Eigen::Index o = 0; o < len; ++o) {
      const Eigen::Index r = ordered ? order[o] : o;
      const Eigen::Index j = start + r;
      double* q = scratch.query.data();
      if (ordered) {
        q = block_queries.data() + r * dim;
      } else {
        ScaleInto(states.row(j), actions.row(j), inv_s, inv_a, q);
      }
      search(reward_tree, index.reward_points, q, index.k_query, scratch.idx.data(),
             scratch.d2.data());
      if (separate_penalty) {
        double* qp = scratch.penalty_query.data();
        ScaleInto(states.row(j), actions.row(j), inv_p, inv_p, qp);
        search(index.penalty_tree.get(), index.penalty_points, qp, index.k_p,
               scratch.penalty_idx.data(), scratch.penalty_d2.data());
      }
      out(j) =
          Combine(model, index, scratch.idx.data(), scratch.d2.data(), scratch.penalty_d2.data());
    }
  }
  return out;
}

}  // namespace

absl::StatusOr<Vector> KnnRewardModel::Evaluate(ConstMatrixRef states,
                                                ConstMatrixRef actions) const {
  CRIRL_RETURN_IF_ERROR(CheckQuery(states, actions));
  CRIRL_RETURN_IF_ERROR(Prepare());
  return EvaluateRows(*this, *index_, states, actions, /*brute_force=*/false);
}

Vector KnnRewardModel::EvaluateSupport() const {
  // Without a callback nothing can stop it.
  (void)Prepare();
  const Index& index = *index_;
  if (index.k_p > 0 && index.penalty_shared) {
    // One search serves both terms already.
    return EvaluateRows(*this, index, states_, actions_, /*brute_force=*/false);
  }
  const size_t n = static_cast<size_t>(num_support());
  const size_t dim = index.dim;
  Scratch scratch(index);
  Vector out(static_cast<Eigen::Index>(n));
  // reward_points row i is support pair i scaled as Evaluate scales a
  // query (ScaleInto), so each search is the one Evaluate makes.
  const std::vector<uint32_t> computed = index.support_order.empty()
                                             ? ZOrder(index.reward_points.data(), n, dim)
                                             : std::vector<uint32_t>();
  const std::vector<uint32_t>& order =
      index.support_order.empty() ? computed : index.support_order;
  const Searcher& reward_tree = index.RewardTree();
  for (uint32_t i : order) {
    SearchSorted(reward_tree, index.reward_points, dim, index.reward_points.data() + i * dim,
                 index.k_query, scratch.idx.data(), scratch.d2.data());
    const double r_hat = KernelMean(scratch.idx.data(), scratch.d2.data(), index.k, rewards_);
    out(i) = index.k_p == 0 ? r_hat : Mix(*this, index, r_hat, index.support_density[i]);
  }
  return out;
}

absl::StatusOr<Vector> KnnRewardModel::EvaluateBruteForce(ConstMatrixRef states,
                                                          ConstMatrixRef actions) const {
  CRIRL_RETURN_IF_ERROR(CheckQuery(states, actions));
  CRIRL_RETURN_IF_ERROR(Prepare());
  return EvaluateRows(*this, *index_, states, actions, /*brute_force=*/true);
}

absl::Status KnnTerminalRewards::Validate() const {
  if (!std::isfinite(continuing_offset)) {
    return absl::InvalidArgumentError("terminal.continuing_offset: must be finite");
  }
  if (!std::isfinite(absorbing_constant)) {
    return absl::InvalidArgumentError("terminal.absorbing_constant: must be finite");
  }
  if (other_terminal_constant.has_value() && !std::isfinite(*other_terminal_constant)) {
    return absl::InvalidArgumentError("terminal.other_terminal_constant: must be finite");
  }
  return absl::OkStatus();
}

double KnnRewardModel::value_lower_bound() const {
  return options_.penalty.enabled ? 0.0 : reward_min_;
}

double KnnRewardModel::value_upper_bound() const {
  return options_.penalty.enabled ? 1.0 : reward_max_;
}

absl::StatusOr<KnnRewardModel> KnnRewardModel::WithTerminal(
    std::optional<KnnTerminalRewards> terminal) const {
  if (terminal.has_value()) CRIRL_RETURN_IF_ERROR(terminal->Validate());
  KnnRewardModel copy = *this;
  copy.terminal_ = std::move(terminal);
  return copy;
}

absl::StatusOr<Vector> KnnRewardModel::EvaluateTransitions(
    ConstMatrixRef states, ConstMatrixRef actions, std::span<const TransitionEnd> ends) const {
  if (static_cast<Eigen::Index>(ends.size()) != states.rows()) {
    return absl::InvalidArgumentError(absl::StrCat("ends: ", ends.size(), " entries, expected ",
                                                   states.rows(), " (one per query)"));
  }
  CRIRL_ASSIGN_OR_RETURN(Vector out, Evaluate(states, actions));
  if (!terminal_.has_value()) return out;
  const KnnTerminalRewards& t = *terminal_;
  for (Eigen::Index j = 0; j < out.size(); ++j) {
    switch (ends[static_cast<size_t>(j)]) {
      case TransitionEnd::kContinues:
        out(j) += t.continuing_offset;
        break;
      case TransitionEnd::kAbsorbing:
        out(j) = t.absorbing_replaces_pair_reward
                     ? t.absorbing_constant
                     : out(j) + t.continuing_offset + t.absorbing_constant;
        break;
      case TransitionEnd::kOtherTerminal:
        out(j) += t.continuing_offset + t.other_terminal_constant.value_or(0.0);
        break;
    }
  }
  return out;
}

absl::StatusOr<KnnRewardModel> KnnRewardModel::WithSupportValues(Vector rewards) const {
  if (rewards.size() != rewards_.size()) {
    return absl::InvalidArgumentError(absl::StrCat("rewards: ", rewards.size(),
                                                   " values, expected ", rewards_.size()));
  }
  if (!rewards.allFinite()) return absl::InvalidArgumentError("rewards: not all finite");
  KnnRewardModel copy = *this;
  copy.rewards_ = std::move(rewards);
  return copy;
}

}  // namespace crirl
