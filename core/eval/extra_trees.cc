#include "core/eval/extra_trees.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"

namespace crirl {
namespace {

// Portable uniform double in [0, 1) from the top 53 bits of one draw
// (std::uniform_real_distribution differs between standard libraries).
double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// A node still to be grown: samples [begin, end) of the working columns.
struct PendingNode {
  int64_t begin;
  int64_t end;
  int32_t depth;
  // The parent whose right child this is (its `next` is set when the node
  // is created); -1 for the root and for left children, which need no link
  // because they directly follow their parent.
  int64_t right_of;
};

}  // namespace

absl::Status ExtraTreesOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(num_trees, 1, "num_trees"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(min_samples_split, 2, "min_samples_split"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(min_samples_leaf, 1, "min_samples_leaf"));
  if (num_candidate_attributes < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "num_candidate_attributes: ", num_candidate_attributes,
        " is negative (0 = all attributes)"));
  }
  return absl::OkStatus();
}

absl::StatusOr<ExtraTreesRegressor> ExtraTreesRegressor::Fit(
    ConstMatrixRef inputs, ConstVectorRef targets,
    const ExtraTreesOptions& options) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const int64_t n = inputs.rows();
  const int32_t d = static_cast<int32_t>(inputs.cols());
  if (n == 0 || d == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "inputs: ", n, " x ", d, ", expected at least one sample and one attribute"));
  }
  if (targets.size() != n) {
    return absl::InvalidArgumentError(absl::StrCat(
        "targets: ", targets.size(), " entries, expected one per input row (", n, ")"));
  }
  if (n > std::numeric_limits<int32_t>::max()) {
    return absl::InvalidArgumentError(
        absl::StrCat("inputs: ", n, " samples exceed 2^31 - 1"));
  }
  if (!inputs.allFinite()) {
    return absl::InvalidArgumentError("inputs: contains a non-finite value");
  }
  if (!targets.allFinite()) {
    return absl::InvalidArgumentError("targets: contains a non-finite value");
  }
  if (options.num_candidate_attributes > d) {
    return absl::InvalidArgumentError(absl::StrCat(
        "num_candidate_attributes: ", options.num_candidate_attributes,
        " exceeds the number of input attributes (", d, ")"));
  }
  const int32_t k_max =
      options.num_candidate_attributes == 0 ? d : options.num_candidate_attributes;
  const int64_t min_leaf = options.min_samples_leaf;
  const int64_t min_split =
      std::max<int64_t>(options.min_samples_split, 2 * min_leaf);

  ExtraTreesRegressor forest;
  forest.options_ = options;
  forest.summary_.num_samples = n;
  forest.summary_.num_inputs = d;
  forest.summary_.num_trees = options.num_trees;
  forest.summary_.num_candidate_attributes = k_max;
  forest.summary_.min_leaf_samples = n;
  forest.roots_.reserve(options.num_trees);

  // Working copies: one contiguous column per attribute plus the targets,
  // permuted together as nodes are partitioned. A tree only needs the set
  // of samples at its root, not their order, so the next tree starts from
  // whatever order the previous one left.
  std::vector<double> x(static_cast<size_t>(n) * d);
  for (int32_t k = 0; k < d; ++k) {
    for (int64_t i = 0; i < n; ++i) x[static_cast<size_t>(k) * n + i] = inputs(i, k);
  }
  std::vector<double> y(targets.data(), targets.data() + n);
  if (targets.innerStride() != 1) {
    for (int64_t i = 0; i < n; ++i) y[i] = targets(i);
  }
  auto column = [&](int32_t k) { return x.data() + static_cast<size_t>(k) * n; };

  std::mt19937_64 rng(options.seed);
  std::vector<PendingNode> stack;
  std::vector<int32_t> candidates(d);
  std::vector<double> lo(d), hi(d);

  for (int32_t tree = 0; tree < options.num_trees; ++tree) {
    forest.roots_.push_back(static_cast<int32_t>(forest.nodes_.size()));
    stack.push_back({0, n, 0, -1});
    while (!stack.empty()) {
      const PendingNode pending = stack.back();
      stack.pop_back();
      const int64_t index = static_cast<int64_t>(forest.nodes_.size());
      if (index >= std::numeric_limits<int32_t>::max()) {
        return absl::ResourceExhaustedError(
            absl::StrCat("the forest exceeds 2^31 - 1 nodes at tree ", tree));
      }
      if (pending.right_of >= 0) {
        forest.nodes_[pending.right_of].next = static_cast<int32_t>(index);
      }
      forest.summary_.max_depth = std::max(forest.summary_.max_depth, pending.depth);
      const int64_t begin = pending.begin, end = pending.end, m = end - begin;

      double sum = 0.0, y_min = y[begin], y_max = y[begin];
      for (int64_t i = begin; i < end; ++i) {
        sum += y[i];
        y_min = std::min(y_min, y[i]);
        y_max = std::max(y_max, y[i]);
      }
      const double mean = sum / static_cast<double>(m);

      int32_t best_feature = -1;
      double best_cut = 0.0;
      if (m >= min_split && y_min < y_max) {
        // Attributes that are not constant on the node.
        int32_t num_active = 0;
        for (int32_t k = 0; k < d; ++k) {
          const double* c = column(k);
          double a = c[begin], b = c[begin];
          for (int64_t i = begin + 1; i < end; ++i) {
            a = std::min(a, c[i]);
            b = std::max(b, c[i]);
          }
          lo[k] = a;
          hi[k] = b;
          if (a < b) candidates[num_active++] = k;
        }
        // K of them without replacement (a partial Fisher-Yates shuffle).
        const int32_t num_drawn = std::min(k_max, num_active);
        for (int32_t j = 0; j < num_drawn && num_drawn < num_active; ++j) {
          const int32_t r =
              j + static_cast<int32_t>(Uniform01(rng) * (num_active - j));
          std::swap(candidates[j], candidates[std::min(r, num_active - 1)]);
        }
        // The variance reduction of a split is
        //   sum_L^2 / n_L + sum_R^2 / n_R - sum^2 / m
        // and with targets centred on the node mean (sum_R = -sum_L, which
        // also avoids cancellation) it is proportional to
        //   sum_L^2 (1 / n_L + 1 / n_R).
        double best_score = -1.0;
        for (int32_t j = 0; j < num_drawn; ++j) {
          const int32_t k = candidates[j];
          double cut = lo[k] + Uniform01(rng) * (hi[k] - lo[k]);
          if (!(cut < hi[k])) cut = lo[k];  // rounding; keeps both sides non-empty
          const double* c = column(k);
          int64_t n_left = 0;
          double sum_left = 0.0;
          for (int64_t i = begin; i < end; ++i) {
            if (c[i] <= cut) {
              ++n_left;
              sum_left += y[i] - mean;
            }
          }
          const int64_t n_right = m - n_left;
          if (n_left < min_leaf || n_right < min_leaf) continue;
          const double score =
              sum_left * sum_left *
              (1.0 / static_cast<double>(n_left) + 1.0 / static_cast<double>(n_right));
          if (score > best_score) {
            best_score = score;
            best_feature = k;
            best_cut = cut;
          }
        }
      }

      if (best_feature < 0) {
        forest.nodes_.push_back({mean, -1, static_cast<int32_t>(m)});
        ++forest.summary_.num_leaves;
        forest.summary_.min_leaf_samples = std::min(forest.summary_.min_leaf_samples, m);
        continue;
      }
      // Partition [begin, end) so that x_best <= cut comes first, moving
      // every column and the targets together.
      const double* split_column = column(best_feature);
      int64_t mid = begin;
      for (int64_t i = begin; i < end; ++i) {
        if (split_column[i] <= best_cut) {
          if (i != mid) {
            for (int32_t k = 0; k < d; ++k) std::swap(column(k)[i], column(k)[mid]);
            std::swap(y[i], y[mid]);
          }
          ++mid;
        }
      }
      forest.nodes_.push_back({best_cut, best_feature, -1});
      // Right pushed first so the left child is created next, at index + 1.
      stack.push_back({mid, end, pending.depth + 1, index});
      stack.push_back({begin, mid, pending.depth + 1, -1});
    }
  }
  forest.summary_.num_nodes = static_cast<int64_t>(forest.nodes_.size());
  return forest;
}

double ExtraTreesRegressor::PredictTree(int32_t root, const double* x,
                                        Eigen::Index stride) const {
  const Node* nodes = nodes_.data();
  int32_t i = root;
  while (nodes[i].feature >= 0) {
    i = x[nodes[i].feature * stride] <= nodes[i].value ? i + 1 : nodes[i].next;
  }
  return nodes[i].value;
}

Vector ExtraTreesRegressor::Predict(ConstMatrixRef inputs) const {
  const Eigen::Index n = inputs.rows();
  const Eigen::Index stride = inputs.outerStride();
  Vector out = Vector::Zero(n);
  // Tree by tree, so one tree's nodes stay in cache across the samples.
  for (const int32_t root : roots_) {
    for (Eigen::Index i = 0; i < n; ++i) {
      out(i) += PredictTree(root, inputs.data() + i, stride);
    }
  }
  out /= static_cast<double>(roots_.size());
  return out;
}

double ExtraTreesRegressor::PredictOne(absl::Span<const double> input) const {
  double total = 0.0;
  for (const int32_t root : roots_) total += PredictTree(root, input.data(), 1);
  return total / static_cast<double>(roots_.size());
}

}  // namespace crirl
