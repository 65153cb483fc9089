#include "proto/convert/job_spec.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "proto/convert/field_error.h"

namespace crirl::convert {
namespace {

int32_t AbsorbingState(const v1::FiniteDomain& d) {
  return d.has_absorbing_state() ? d.absorbing_state() : -1;
}

absl::StatusOr<double> BcL2(const v1::JobSpec& spec) {
  if (!(spec.bc_l2() >= 0.0) || !std::isfinite(spec.bc_l2())) {
    return Invalid("spec.bc_l2", absl::StrCat(spec.bc_l2(), " must be finite and >= 0"));
  }
  return spec.bc_l2();
}

// A wire enum value as its core value by `table` (UNSPECIFIED listed with
// the default's value); InvalidArgument "field: unknown value N" otherwise.
template <typename Wire, typename Core>
absl::StatusOr<Core> FromWire(Wire value, const char* field,
                              std::initializer_list<std::pair<Wire, Core>> table) {
  for (const auto& [wire, core] : table) {
    if (wire == value) return core;
  }
  return Invalid(field, absl::StrCat("unknown value ", static_cast<int>(value)));
}

// ECO-R mode, criterion, tolerances and the tr-heu ratio: the part of a
// JobSpec that means the same for finite and continuous jobs.
absl::Status ApplySharedOptions(const v1::JobSpec& spec, EcoQOptions* eco_q, EcoROptions* eco_r,
                                SelectionOptions* selection, SolverPath* solver) {
  CRIRL_ASSIGN_OR_RETURN(*solver, (FromWire<v1::SolverPath, SolverPath>(
                                       spec.solver(), "spec.solver",
                                       {{v1::SOLVER_PATH_UNSPECIFIED, SolverPath::kAuto},
                                        {v1::SOLVER_PATH_AUTO, SolverPath::kAuto},
                                        {v1::SOLVER_PATH_REDUCED, SolverPath::kReduced},
                                        {v1::SOLVER_PATH_DENSE, SolverPath::kDense}})));
  if (spec.has_sdp_epsilon()) {
    if (!(spec.sdp_epsilon() >= 0.0) || !std::isfinite(spec.sdp_epsilon())) {
      return Invalid("spec.sdp_epsilon", absl::StrCat(spec.sdp_epsilon(), " must be >= 0"));
    }
    selection->sdp.epsilon = spec.sdp_epsilon();
  }
  CRIRL_ASSIGN_OR_RETURN(eco_r->mode, (FromWire<v1::EcoRMode, EcoRMode>(
                                           spec.eco_r_mode(), "spec.eco_r_mode",
                                           {{v1::ECO_R_MODE_UNSPECIFIED, EcoRMode::kModelFree},
                                            {v1::ECO_R_MODE_MODEL_FREE, EcoRMode::kModelFree},
                                            {v1::ECO_R_MODE_MODEL_BASED, EcoRMode::kModelBased}})));
  CRIRL_ASSIGN_OR_RETURN(
      selection->criterion,
      (FromWire<v1::Criterion, Criterion>(spec.criterion(), "spec.criterion",
                                          {{v1::CRITERION_UNSPECIFIED, Criterion::kTraceProjection},
                                           {v1::CRITERION_TR_PROJ, Criterion::kTraceProjection},
                                           {v1::CRITERION_TR_HEU, Criterion::kTraceHeuristic},
                                           {v1::CRITERION_TR_OPT, Criterion::kTraceOpt},
                                           {v1::CRITERION_ME_OPT, Criterion::kMaxEigenvalueOpt}})));
  if (spec.eco_q_tolerance() != 0.0) {
    if (!(spec.eco_q_tolerance() > 0.0 && spec.eco_q_tolerance() < 1.0)) {
      return Invalid("spec.eco_q_tolerance",
                     absl::StrCat(spec.eco_q_tolerance(), " is outside (0, 1) (0 = default)"));
    }
    eco_q->relative_tolerance = spec.eco_q_tolerance();
  }
  if (spec.eco_r_tolerance() != 0.0) {
    if (!(spec.eco_r_tolerance() > 0.0 && spec.eco_r_tolerance() < 1.0)) {
      return Invalid("spec.eco_r_tolerance",
                     absl::StrCat(spec.eco_r_tolerance(), " is outside (0, 1) (0 = default)"));
    }
    eco_r->relative_tolerance = spec.eco_r_tolerance();
  }
  if (spec.has_definiteness_ratio()) {
    if (!(spec.definiteness_ratio() >= 0.0 && spec.definiteness_ratio() <= 1.0)) {
      return Invalid("spec.definiteness_ratio",
                     absl::StrCat(spec.definiteness_ratio(), " is outside [0, 1]"));
    }
    selection->definiteness_ratio = spec.definiteness_ratio();
  }
  return absl::OkStatus();
}


// A policy standard deviation whose square (the variance) is a normal,
// finite double: 1e200 overflowed to an infinite variance ("spec:
// covariance") and 1e-200 underflowed to 0, accepted here and failing the
// job later.
constexpr double kMinSigma = 1e-100;
constexpr double kMaxSigma = 1e100;
bool SigmaInRange(double sigma) { return sigma >= kMinSigma && sigma <= kMaxSigma; }

// gaussian_linear (or no policy): Sigma = diag(sigma^2), sigma empty = 1.
absl::Status ApplyLinearPolicy(const v1::JobSpec& spec, const v1::ContinuousDomain& d,
                               ContinuousCrIrlOptions* o) {
  o->policy = ContinuousPolicyModel::kGaussianLinear;
  const v1::GaussianLinearPolicySpec& g = spec.gaussian_linear();
  if (g.sigma_size() != 0 && g.sigma_size() != d.action_dim()) {
    return Invalid("spec.gaussian_linear.sigma",
                   absl::StrCat(g.sigma_size(), " values, expected action_dim = ", d.action_dim(),
                                " (or none for 1)"));
  }
  o->covariance = Matrix::Identity(d.action_dim(), d.action_dim());
  for (int i = 0; i < g.sigma_size(); ++i) {
    if (!SigmaInRange(g.sigma(i))) {
      return Invalid(absl::StrCat("spec.gaussian_linear.sigma[", i, "]"),
                     absl::StrCat(g.sigma(i), " must be in [", kMinSigma, ", ", kMaxSigma,
                                  "] (its square is the policy's variance)"));
    }
    o->covariance(i, i) = g.sigma(i) * g.sigma(i);
  }
  o->gain = g.diagonal() ? GainStructure::kDiagonal : GainStructure::kFull;
  if (spec.theta_size() > 0) {
    CRIRL_ASSIGN_OR_RETURN(Vector theta, FiniteVector("spec.theta", spec.theta()));
    const int64_t expected = g.diagonal() ? std::min(d.state_dim(), d.action_dim())
                                          : int64_t{d.state_dim()} * d.action_dim();
    if (theta.size() != expected) {
      return Invalid("spec.theta", absl::StrCat("size ", theta.size(), " but the policy has ",
                                                expected, " parameters"));
    }
    o->theta = std::move(theta);
  }
  return absl::OkStatus();
}

// gaussian_rbf: eq. (5.8) with a scalar action; 0 fields take the defaults
// (5 centres per dimension, the grid-spacing width, sigma 1).
absl::Status ApplyRbfPolicy(const v1::JobSpec& spec, const v1::ContinuousDomain& d,
                            ContinuousCrIrlOptions* o) {
  const v1::GaussianRbfPolicySpec& r = spec.gaussian_rbf();
  o->policy = ContinuousPolicyModel::kGaussianRbf;
  if (d.action_dim() != 1) {
    return Invalid("spec.gaussian_rbf",
                   absl::StrCat("the RBF policy (eq. 5.8) has a scalar action; the dataset has "
                                "action_dim = ",
                                d.action_dim(), " (use gaussian_linear)"));
  }
  if (r.centres_per_dim() < 0) {
    return Invalid("spec.gaussian_rbf.centres_per_dim",
                   absl::StrCat(r.centres_per_dim(), " must be >= 1 (0 = default ",
                                o->rbf.centres_per_dim, ")"));
  }
  if (r.centres_per_dim() > 0) o->rbf.centres_per_dim = r.centres_per_dim();
  double centres = 1.0;
  for (int32_t i = 0; i < std::max(1, d.state_dim()); ++i) centres *= o->rbf.centres_per_dim;
  if (centres > static_cast<double>(o->rbf.max_centres)) {
    return Invalid("spec.gaussian_rbf.centres_per_dim",
                   absl::StrCat(o->rbf.centres_per_dim, "^", d.state_dim(), " = ", centres,
                                " centres exceed the limit ", o->rbf.max_centres));
  }
  if (!(r.width() >= 0.0) || !std::isfinite(r.width())) {
    return Invalid("spec.gaussian_rbf.width",
                   absl::StrCat(r.width(), " must be finite and > 0 (0 = the grid default)"));
  }
  o->rbf.width = r.width();
  if (r.sigma() != 0.0 && !SigmaInRange(r.sigma())) {
    return Invalid("spec.gaussian_rbf.sigma",
                   absl::StrCat(r.sigma(), " must be in [", kMinSigma, ", ", kMaxSigma,
                                "] (0 = default 1; its square is the policy's variance)"));
  }
  const double sigma = r.sigma() > 0.0 ? r.sigma() : 1.0;
  o->covariance = Matrix::Constant(1, 1, sigma * sigma);
  o->rbf.bias = r.bias();
  if (spec.theta_size() > 0) {
    CRIRL_ASSIGN_OR_RETURN(Vector theta, FiniteVector("spec.theta", spec.theta()));
    const int64_t expected = static_cast<int64_t>(centres) + (r.bias() ? 1 : 0);
    if (theta.size() != expected) {
      return Invalid("spec.theta", absl::StrCat("size ", theta.size(), " but the RBF policy has ",
                                                expected, " parameters"));
    }
    o->theta = std::move(theta);
  }
  return absl::OkStatus();
}

// The continuous-only fields of the shaping step and the dense solver, as
// (given, name) pairs.
std::vector<std::pair<bool, std::string>> ContinuousOnlyFields(const v1::JobSpec& spec) {
  return {{spec.value_estimator() != v1::VALUE_ESTIMATOR_UNSPECIFIED, "spec.value_estimator"},
          {spec.has_value_neighbors(), "spec.value_neighbors"},
          {spec.has_value_bandwidth(), "spec.value_bandwidth"},
          {spec.value_bandwidth_rule() != v1::VALUE_BANDWIDTH_RULE_UNSPECIFIED,
           "spec.value_bandwidth_rule"},
          {spec.has_max_samples(), "spec.max_samples"},
          {spec.absorbing_rule() != v1::ABSORBING_RULE_UNSPECIFIED, "spec.absorbing_rule"},
          {spec.has_absorbing_margin(), "spec.absorbing_margin"},
          {spec.generalize() != v1::GENERALIZATION_UNSPECIFIED, "spec.generalize"},
          {spec.has_basis_size(), "spec.basis_size"},
          {spec.has_holdout_folds(), "spec.holdout_folds"}};
}

// The V estimate of the shaping step and the dense solver's sample limit
// (continuous only); unset fields keep the core defaults.
absl::Status ApplyValueOptions(const v1::JobSpec& spec, ContinuousCrIrlOptions* o) {
  CRIRL_ASSIGN_OR_RETURN(
      o->value_estimator,
      (FromWire<v1::ValueEstimator, ValueEstimator>(
          spec.value_estimator(), "spec.value_estimator",
          {{v1::VALUE_ESTIMATOR_UNSPECIFIED, ValueEstimator::kKernelImportance},
           {v1::VALUE_ESTIMATOR_KERNEL_IMPORTANCE, ValueEstimator::kKernelImportance},
           {v1::VALUE_ESTIMATOR_AUTHORS, ValueEstimator::kAuthors}})));
  CRIRL_ASSIGN_OR_RETURN(
      o->value_bandwidth_rule,
      (FromWire<v1::ValueBandwidthRule, ValueBandwidthRule>(
          spec.value_bandwidth_rule(), "spec.value_bandwidth_rule",
          {{v1::VALUE_BANDWIDTH_RULE_UNSPECIFIED, ValueBandwidthRule::kMedianNeighbour},
           {v1::VALUE_BANDWIDTH_RULE_MEDIAN, ValueBandwidthRule::kMedianNeighbour},
           {v1::VALUE_BANDWIDTH_RULE_ADAPTIVE, ValueBandwidthRule::kAdaptive},
           {v1::VALUE_BANDWIDTH_RULE_SCALE, ValueBandwidthRule::kStateScale}})));
  CRIRL_ASSIGN_OR_RETURN(
      o->absorbing.rule,
      (FromWire<v1::AbsorbingRule, AbsorbingRule>(
          spec.absorbing_rule(), "spec.absorbing_rule",
          {{v1::ABSORBING_RULE_UNSPECIFIED, AbsorbingRule::kBest},
           {v1::ABSORBING_RULE_BEST, AbsorbingRule::kBest},
           {v1::ABSORBING_RULE_AUTHORS, AbsorbingRule::kAuthors},
           {v1::ABSORBING_RULE_ECO_R, AbsorbingRule::kEcoR},
           {v1::ABSORBING_RULE_NONE, AbsorbingRule::kNone}})));
  CRIRL_ASSIGN_OR_RETURN(
      o->generalize.method,
      (FromWire<v1::Generalization, Generalization>(
          spec.generalize(), "spec.generalize",
          {{v1::GENERALIZATION_UNSPECIFIED, GeneralizeOptions().method},
           {v1::GENERALIZATION_NONE, Generalization::kNone},
           {v1::GENERALIZATION_Q_BASIS, Generalization::kQBasis},
           {v1::GENERALIZATION_REWARD_BASIS, Generalization::kRewardBasis},
           {v1::GENERALIZATION_SCALED_KNN, Generalization::kScaledExtension},
           {v1::GENERALIZATION_Q_BASIS_SCALED, Generalization::kQBasisScaled},
           {v1::GENERALIZATION_REWARD_BASIS_SCALED, Generalization::kRewardBasisScaled}})));
  if (spec.has_basis_size()) {
    if (spec.basis_size() < 1) {
      return Invalid("spec.basis_size", absl::StrCat(spec.basis_size(), " must be >= 1"));
    }
    o->generalize.basis_size = spec.basis_size();
  }
  if (spec.has_holdout_folds()) {
    if (spec.holdout_folds() != 0 && spec.holdout_folds() < 2) {
      return Invalid("spec.holdout_folds",
                     absl::StrCat(spec.holdout_folds(), " must be 0 (off) or >= 2"));
    }
    o->holdout.folds = spec.holdout_folds();
  }
  if (spec.has_absorbing_margin()) {
    if (!(spec.absorbing_margin() >= 0.0) || !std::isfinite(spec.absorbing_margin())) {
      return Invalid("spec.absorbing_margin",
                     absl::StrCat(spec.absorbing_margin(), " must be finite and >= 0"));
    }
    o->absorbing.margin = spec.absorbing_margin();
  }
  if (spec.has_value_neighbors()) {
    if (spec.value_neighbors() < 1) {
      return Invalid("spec.value_neighbors", absl::StrCat(spec.value_neighbors(), " must be >= 1"));
    }
    o->value_neighbors = spec.value_neighbors();
  }
  if (spec.has_value_bandwidth()) {
    if (!(spec.value_bandwidth() >= 0.0) || !std::isfinite(spec.value_bandwidth())) {
      return Invalid("spec.value_bandwidth",
                     absl::StrCat(spec.value_bandwidth(),
                                  " must be finite and >= 0 (0 = value_bandwidth_rule)"));
    }
    o->value_bandwidth = spec.value_bandwidth();
  }
  if (spec.has_max_samples()) {
    if (spec.max_samples() < 1) {
      return Invalid("spec.max_samples", absl::StrCat(spec.max_samples(), " must be >= 1"));
    }
    o->max_samples = spec.max_samples();
  }
  return absl::OkStatus();
}

// The episode bootstrap (both domains): replicates unset / 0 = none; the
// seed is the job's. The server's cap on replicates is its own check
// (server/jobs/job_memory.h CheckBootstrapReplicates).
absl::Status ApplyBootstrap(const v1::JobSpec& spec, BootstrapOptions* o) {
  if (spec.has_bootstrap_replicates()) {
    const int32_t r = spec.bootstrap_replicates();
    if (r < 0 || r == 1) {
      return Invalid("spec.bootstrap_replicates", absl::StrCat(r, " must be 0 (off) or >= 2"));
    }
    o->replicates = r;
  }
  if (spec.has_bootstrap_level()) {
    const double level = spec.bootstrap_level();
    if (!(level > 0.0 && level < 1.0)) {
      return Invalid("spec.bootstrap_level", absl::StrCat(level, " must be in (0, 1)"));
    }
    o->level = level;
  }
  o->seed = spec.seed();
  return absl::OkStatus();
}

}  // namespace

KnnRewardOptions ToKnnOptions(const v1::KnnRewardSpec& k) {
  KnnRewardOptions o;
  if (k.neighbors() != 0) o.num_neighbors = k.neighbors();
  if (k.state_bandwidth() != 0.0) o.state_bandwidth = k.state_bandwidth();
  if (k.action_bandwidth() != 0.0) o.action_bandwidth = k.action_bandwidth();
  o.penalty.enabled = k.penalize();
  if (k.has_alpha()) o.penalty.alpha = k.alpha();  // 0 is a valid weight: presence decides
  if (k.penalty_neighbors() != 0) o.penalty.num_neighbors = k.penalty_neighbors();
  if (k.penalty_bandwidth() != 0.0) o.penalty.bandwidth = k.penalty_bandwidth();
  return o;
}

v1::KnnRewardSpec FromKnnOptions(const KnnRewardOptions& o) {
  v1::KnnRewardSpec k;
  k.set_neighbors(o.num_neighbors);
  k.set_state_bandwidth(o.state_bandwidth);
  k.set_action_bandwidth(o.action_bandwidth);
  k.set_penalize(o.penalty.enabled);
  k.set_alpha(o.penalty.alpha);
  k.set_penalty_neighbors(o.penalty.num_neighbors);
  k.set_penalty_bandwidth(o.penalty.bandwidth);
  return k;
}


absl::StatusOr<CrIrlOptions> ToFiniteOptions(const v1::JobSpec& spec,
                                             const v1::DatasetHeader& header) {
  if (!header.has_finite()) {
    return Invalid("spec.dataset_id", "the dataset is not finite");
  }
  const v1::FiniteDomain& d = header.finite();
  CrIrlOptions o;
  switch (spec.policy_case()) {
    case v1::JobSpec::kGaussianLinear:
      return Invalid("spec.policy",
                     "gaussian_linear needs a continuous dataset; use boltzmann for a finite "
                     "dataset");
    case v1::JobSpec::kGaussianRbf:
      return Invalid("spec.policy",
                     "gaussian_rbf needs a continuous dataset; use boltzmann for a finite "
                     "dataset");
    case v1::JobSpec::kBoltzmann:
      o.eps = spec.boltzmann().eps();
      if (!(o.eps >= 0.0 && o.eps < 1.0)) {
        return Invalid("spec.boltzmann.eps", absl::StrCat(o.eps, " is outside [0, 1)"));
      }
      break;
    default:
      break;  // unset: eps-Boltzmann with eps = 0
  }
  if (spec.has_knn()) {
    return Invalid("spec.knn", "k-NN reward options only apply to continuous datasets");
  }
  if (spec.theta_size() > 0) {
    const int64_t num_features =
        d.state_features_size() > 0 ? d.state_features(0).values_size() : d.num_states();
    const int64_t num_params = int64_t{d.num_actions()} * num_features;
    if (spec.theta_size() != num_params) {
      return Invalid("spec.theta",
                     absl::StrCat("size ", spec.theta_size(), " but the policy has ", num_params,
                                  " parameters (", d.num_actions(), " actions x ",
                                  num_features, " features)"));
    }
    CRIRL_ASSIGN_OR_RETURN(o.theta, FiniteVector("spec.theta", spec.theta()));
  }
  if (spec.has_bc_l2()) {
    CRIRL_ASSIGN_OR_RETURN(o.bc.l2, BcL2(spec));
  }
  CRIRL_RETURN_IF_ERROR(ApplySharedOptions(spec, &o.eco_q, &o.eco_r, &o.selection, &o.solver));
  CRIRL_ASSIGN_OR_RETURN(
      o.occupancy,
      (FromWire<v1::OccupancyEstimator, OccupancyEstimator>(
          spec.occupancy(), "spec.occupancy",
          {{v1::OCCUPANCY_ESTIMATOR_UNSPECIFIED, OccupancyEstimator::kStateTimesPolicy},
           {v1::OCCUPANCY_ESTIMATOR_STATE_TIMES_POLICY, OccupancyEstimator::kStateTimesPolicy},
           {v1::OCCUPANCY_ESTIMATOR_MONTE_CARLO, OccupancyEstimator::kMonteCarlo}})));
  for (const auto& [present, field] : ContinuousOnlyFields(spec)) {
    if (present) return Invalid(field, "only applies to continuous datasets");
  }
  if (spec.has_unvisited_penalty()) {
    if (!std::isfinite(spec.unvisited_penalty())) {
      return Invalid("spec.unvisited_penalty",
                     absl::StrCat(spec.unvisited_penalty(), " is not finite"));
    }
    o.completion.unvisited_penalty = spec.unvisited_penalty();
  }
  o.completion.absorbing_state = AbsorbingState(d);
  CRIRL_RETURN_IF_ERROR(ApplyBootstrap(spec, &o.bootstrap));
  // Backstops for anything the checks above did not name (a core option
  // added later): still InvalidArgument, under the spec.
  if (absl::Status st = o.Validate(); !st.ok()) {
    return Invalid("spec", std::string(st.message()));
  }
  if (absl::Status st = o.completion.Validate(d.num_states()); !st.ok()) {
    return Invalid("header.finite", std::string(st.message()));
  }
  return o;
}

absl::StatusOr<ContinuousCrIrlOptions> ToContinuousOptions(const v1::JobSpec& spec,
                                                           const v1::DatasetHeader& header) {
  if (!header.has_continuous()) {
    return Invalid("spec.dataset_id", "the dataset is not continuous");
  }
  const v1::ContinuousDomain& d = header.continuous();
  ContinuousCrIrlOptions o;
  if (spec.policy_case() == v1::JobSpec::kBoltzmann) {
    return Invalid("spec.policy",
                   "boltzmann needs a finite dataset; use gaussian_linear for a continuous one");
  }
  if (spec.policy_case() == v1::JobSpec::kGaussianRbf) {
    CRIRL_RETURN_IF_ERROR(ApplyRbfPolicy(spec, d, &o));
  } else {
    CRIRL_RETURN_IF_ERROR(ApplyLinearPolicy(spec, d, &o));
  }
  if (spec.has_bc_l2()) {
    CRIRL_ASSIGN_OR_RETURN(o.bc_ridge, BcL2(spec));
  }
  if (spec.has_unvisited_penalty()) {
    return Invalid("spec.unvisited_penalty",
                   "only applies to finite datasets; continuous rewards use knn.penalize");
  }
  CRIRL_RETURN_IF_ERROR(ApplySharedOptions(spec, &o.eco_q, &o.eco_r, &o.selection, &o.solver));
  if (o.eco_r.mode != EcoRMode::kModelFree) {
    return Invalid("spec.eco_r_mode", "continuous datasets support model-free ECO-R only");
  }
  if (spec.occupancy() != v1::OCCUPANCY_ESTIMATOR_UNSPECIFIED) {
    return Invalid("spec.occupancy", "only applies to finite datasets");
  }
  CRIRL_RETURN_IF_ERROR(ApplyValueOptions(spec, &o));
  o.knn = ToKnnOptions(spec.knn());
  if (absl::Status st = o.knn.Validate(); !st.ok()) {
    // The core names its own fields ("penalty.alpha: ..."): name the spec's.
    static constexpr std::pair<const char*, const char*> kWire[] = {
        {"penalty.num_neighbors", "spec.knn.penalty_neighbors"},
        {"penalty.bandwidth", "spec.knn.penalty_bandwidth"},
        {"penalty.alpha", "spec.knn.alpha"},
        {"num_neighbors", "spec.knn.neighbors"},
        {"state_bandwidth", "spec.knn.state_bandwidth"},
        {"action_bandwidth", "spec.knn.action_bandwidth"}};
    const std::string message(st.message());
    for (const auto& [core, wire] : kWire) {
      const std::string prefix = absl::StrCat(core, ": ");
      if (absl::StartsWith(message, prefix)) {
        return absl::InvalidArgumentError(
            absl::StrCat(wire, message.substr(prefix.size() - 2)));
      }
    }
    return Invalid("spec.knn", message);
  }
  CRIRL_RETURN_IF_ERROR(ApplyBootstrap(spec, &o.bootstrap));
  if (absl::Status st = o.Validate(); !st.ok()) {
    return Invalid("spec", std::string(st.message()));
  }
  return o;
}

absl::StatusOr<JobOptions> ToJobOptions(const v1::JobSpec& spec,
                                        const v1::DatasetHeader& header) {
  if (header.has_continuous()) {
    CRIRL_ASSIGN_OR_RETURN(ContinuousCrIrlOptions o, ToContinuousOptions(spec, header));
    return JobOptions(std::move(o));
  }
  CRIRL_ASSIGN_OR_RETURN(CrIrlOptions o, ToFiniteOptions(spec, header));
  return JobOptions(std::move(o));
}

std::span<const CoreOptionField> CoreOptionFields() {
  static constexpr CoreOptionField kSpecFieldOf[] = {
      {"eco_q.relative_tolerance", "spec.eco_q_tolerance"},
      {"eco_r.relative_tolerance", "spec.eco_r_tolerance"},
      {"eco_r.mode", "spec.eco_r_mode"},
      {"selection.criterion", "spec.criterion"},
      {"selection.definiteness_ratio", "spec.definiteness_ratio"},
      {"selection.sdp", "spec.sdp_epsilon"},
      {"completion.unvisited_penalty", "spec.unvisited_penalty"},
      {"rbf.centres_per_dim", "spec.gaussian_rbf.centres_per_dim"},
      {"rbf.width", "spec.gaussian_rbf.width"},
      {"bc.l2", "spec.bc_l2"},
      {"penalty.alpha", "spec.knn.alpha"},
      {"penalty.bandwidth", "spec.knn.penalty_bandwidth"},
      {"penalty.num_neighbors", "spec.knn.penalty_neighbors"},
      {"absorbing.rule", "spec.absorbing_rule"},
      {"absorbing.margin", "spec.absorbing_margin"},
      {"generalize.basis_size", "spec.basis_size"},
      {"holdout.folds", "spec.holdout_folds"}};
  return kSpecFieldOf;
}

absl::Status ForClient(const absl::Status& core_failure) {
  if (core_failure.ok()) return core_failure;
  std::string text(core_failure.message().data(), core_failure.message().size());
  for (const auto& [path, field] : CoreOptionFields()) {
    for (size_t at = text.find(path); at != std::string::npos; at = text.find(path, at + field.size())) {
      text.replace(at, path.size(), field);
    }
  }
  if (text.find("the ECO-R space is empty") != std::string::npos) {
    absl::StrAppend(&text, "; with one-hot (tabular) features upload the dataset's state features "
                           "(header.finite.state_features, e.g. the features.csv of `crirl taxi generate`), "
                           "or set spec.eco_r_mode model-based");
  }
  return absl::Status(core_failure.code(), text);
}

}  // namespace crirl::convert
