// Extremely randomized trees for regression (Geurts, Ernst and Wehenkel
// 2006, "Extremely randomized trees", Machine Learning 63), the regressor of
// fitted Q-iteration in thesis 5.4 ("50 Extremely Randomized Trees,
// criterion: mse, min samples split: 5, min samples leaf: 2").
//
// Each tree is grown on the whole training set (no bootstrap). At a node
// with samples S:
//   - S becomes a leaf (holding the mean target of S) if |S| <
//     min_samples_split, |S| < 2 min_samples_leaf, all targets in S are
//     equal, or every input attribute is constant on S;
//   - otherwise K attributes are drawn without replacement among those not
//     constant on S (K = num_candidate_attributes, all of them by default:
//     Geurts et al.'s default for regression), and for each a cut point c is
//     drawn uniformly in [min_S x_k, max_S x_k); the split x_k <= c goes left.
//     Candidates leaving fewer than min_samples_leaf samples on one side are
//     rejected (scikit-learn's rule; the 2006 paper has no leaf minimum);
//     among the rest the one with the largest variance reduction (the mse
//     criterion) is kept. If all K are rejected the node is a leaf.
// The ensemble predicts the average of its trees' predictions.
//
// Implementation: trees are grown iteratively (an explicit stack, so depth
// is limited only by memory, never by the call stack) over per-attribute
// column copies of the inputs that are partitioned in place, so every scan
// at a node is contiguous. Nodes of all trees live in one flat array in
// pre-order (the left child follows its parent), 16 bytes each.
#ifndef CRIRL_CORE_EVAL_EXTRA_TREES_H_
#define CRIRL_CORE_EVAL_EXTRA_TREES_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/base/types.h"

namespace crirl {

struct ExtraTreesOptions {
  int32_t num_trees = 50;          // M, >= 1
  int32_t min_samples_split = 5;   // n_min, >= 2
  int32_t min_samples_leaf = 2;    // >= 1
  // K attributes drawn at each node; 0 = all input attributes. Must not
  // exceed the number of inputs (checked by Fit).
  int32_t num_candidate_attributes = 0;
  uint64_t seed = 1;  // one std::mt19937_64 drives all trees, in order

  // InvalidArgument naming the field if a bound above is violated.
  absl::Status Validate() const;
};

// What Fit built.
struct ExtraTreesSummary {
  int64_t num_samples = 0;
  int32_t num_inputs = 0;
  int32_t num_trees = 0;
  int32_t num_candidate_attributes = 0;  // K actually used
  int64_t num_nodes = 0;                 // over all trees
  int64_t num_leaves = 0;
  int32_t max_depth = 0;                 // root = depth 0
  int64_t min_leaf_samples = 0;          // smallest leaf over all trees
};

class ExtraTreesRegressor {
 public:
  // Grows options.num_trees trees on (inputs, targets): inputs is
  // num_samples x num_inputs (one sample per row), targets has num_samples
  // entries. InvalidArgument on bad options, empty or mismatched data,
  // non-finite values, or num_candidate_attributes > num_inputs.
  // Deterministic given options.seed.
  static absl::StatusOr<ExtraTreesRegressor> Fit(
      ConstMatrixRef inputs, ConstVectorRef targets,
      const ExtraTreesOptions& options = {});

  // Ensemble predictions for each row of `inputs` (num_inputs columns;
  // precondition, checked only by Eigen debug asserts).
  Vector Predict(ConstMatrixRef inputs) const;
  // The prediction for one sample; input.size() == num_inputs(). (Not an
  // overload of Predict: absl::Span would also bind to an Eigen matrix.)
  double PredictOne(absl::Span<const double> input) const;

  int32_t num_inputs() const { return summary_.num_inputs; }
  int32_t num_trees() const { return summary_.num_trees; }
  const ExtraTreesSummary& summary() const { return summary_; }
  const ExtraTreesOptions& options() const { return options_; }

 private:
  // feature >= 0: internal node, go left (index + 1) if x[feature] <= value,
  // else to `next`. feature < 0: leaf with mean `value` of `next` samples.
  struct Node {
    double value;
    int32_t feature;
    int32_t next;
  };

  ExtraTreesRegressor() = default;
  double PredictTree(int32_t root, const double* x, Eigen::Index stride) const;

  ExtraTreesOptions options_;
  ExtraTreesSummary summary_;
  std::vector<Node> nodes_;
  std::vector<int32_t> roots_;  // index of each tree's root in nodes_
};

}  // namespace crirl

#endif  // CRIRL_CORE_EVAL_EXTRA_TREES_H_
