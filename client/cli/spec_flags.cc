#include "client/cli/spec_flags.h"

#include <algorithm>
#include <string_view>
#include <utility>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/generated_enum_reflection.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "client/cli/choice_flag.h"
#include "core/continuous/continuous_crirl.h"
#include "core/crirl.h"
#include "core/formats/csv.h"
#include "core/continuous/knn_reward.h"
#include "core/base/status_macros.h"

namespace crirl::cli {
namespace {

// The value of a proto enum that `name` spells as a flag value: the value's
// name without the enum's prefix (that of its UNSPECIFIED value), in lower
// case with '-' for '_' (CRITERION_TR_PROJ is "tr-proj"). `name` has passed
// the core's parser already, whose names are these.
template <typename Enum>
absl::StatusOr<Enum> ProtoChoice(const std::string& flag, std::string_view name) {
  const google::protobuf::EnumDescriptor* d = google::protobuf::GetEnumDescriptor<Enum>();
  const std::string& unspecified = d->value(0)->name();  // <PREFIX>UNSPECIFIED
  const size_t prefix = unspecified.size() - std::string_view("UNSPECIFIED").size();
  for (int i = 1; i < d->value_count(); ++i) {
    std::string choice = absl::AsciiStrToLower(d->value(i)->name().substr(prefix));
    std::replace(choice.begin(), choice.end(), '_', '-');
    if (name == choice) return static_cast<Enum>(d->value(i)->number());
  }
  return absl::InternalError(absl::StrCat(flag, ": \"", std::string(name), "\" has no wire value"));
}

// A choice flag checked by the core's parser (its message, which names the
// choices), then carried as the proto enum of the same name: `set` is the
// spec's setter of that field (&v1::JobSpec::set_criterion).
template <typename Enum, typename Parse, typename NameOf>
absl::Status SetChoice(const std::string& flag, const std::string& value, Parse parse,
                       NameOf name_of, void (v1::JobSpec::*set)(Enum), v1::JobSpec* spec) {
  auto parsed = parse(value);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(flag, ": ", parsed.status().message()));
  }
  CRIRL_ASSIGN_OR_RETURN(const Enum wire, ProtoChoice<Enum>(flag, name_of(*parsed)));
  (spec->*set)(wire);
  return absl::OkStatus();
}

// A value the wire reads as "the default" that the solver rejects.
absl::Status RefuseZero(const char* flag, const char* option, bool given_zero,
                        const char* requirement) {
  if (!given_zero) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat(flag, " (", option, "): 0 must be ", requirement));
}

bool Given(const std::vector<const CLI::Option*>& options, std::string* name) {
  for (const CLI::Option* option : options) {
    if (option->count() > 0) {
      *name = option->get_name();
      return true;
    }
  }
  return false;
}

}  // namespace

void AddSpecFlags(CLI::App* app, SpecFlags* f) {
  const std::string continuous_group = "Continuous data (header state_0.., action_0..)";
  auto finite = [&](CLI::Option* option) {
    f->finite_only.push_back(option);
    return option;
  };
  auto continuous = [&](CLI::Option* option) {
    option->group(continuous_group);
    f->continuous_only.push_back(option);
    return option;
  };
  const CrIrlOptions finite_defaults;
  const ContinuousCrIrlOptions continuous_defaults;
  const KnnRewardOptions knn;

  app->add_option("--theta", f->theta, "expert theta CSV (skips behavioural cloning)");
  finite(app->add_option("--eps", f->eps, "eps of the eps-Boltzmann policy model")
             ->capture_default_str());
  app->add_option("--l2", f->l2,
                  absl::StrCat("L2 penalty of behavioural cloning (default ", finite_defaults.bc.l2,
                               "; continuous: the ridge of the fit, as --bc-ridge)"));
  app->add_option("--criterion", f->criterion, "tr-proj | tr-heu | tr-opt | me-opt")
      ->capture_default_str();
  app->add_option("--solver", f->solver,
                  "auto | reduced | dense (auto: dense for tr-heu, reduced otherwise)")
      ->capture_default_str();
  app->add_option("--sdp-epsilon", f->sdp_epsilon,
                  "tr-opt/me-opt margin: H + eps I <= 0 (default 0)");
  app->add_option("--eco-r", f->eco_r, "model-free | model-based")->capture_default_str();
  finite(app->add_option("--occupancy", f->occupancy,
                         "state-times-policy (4.9) | monte-carlo (4.8)")
             ->capture_default_str());
  app->add_option("--eco-q-tolerance", f->eco_q_tolerance,
                  absl::StrCat("relative SVD tolerance for ECO-Q (default ",
                               finite_defaults.eco_q.relative_tolerance, ")"));
  app->add_option("--eco-r-tolerance", f->eco_r_tolerance,
                  absl::StrCat("relative SVD tolerance for ECO-R (default ",
                               finite_defaults.eco_r.relative_tolerance, ")"));
  app->add_option("--definiteness-ratio", f->definiteness_ratio,
                  absl::StrCat("tr-heu filter ratio r (default ",
                               finite_defaults.selection.definiteness_ratio, ")"));
  finite(app->add_option("--unvisited-penalty", f->unvisited_penalty,
                         "reward of unvisited pairs (default: min over visited)"));
  app->add_option("--bootstrap", f->bootstrap,
                  "episode bootstrap: re-solve on N resamples of the episodes and report "
                  "per-pair reward intervals (0 = off; else >= 2)");
  app->add_option("--bootstrap-level", f->bootstrap_level,
                  absl::StrCat("--bootstrap: coverage of the central intervals, in (0, 1) "
                               "(default ", kDefaultBootstrapLevel, ")"));
  app->add_option("--seed", f->seed, "the job's seed (the bootstrap's resampling)")
      ->capture_default_str();

  continuous(app->add_option("--sigma", f->sigma,
                             "policy std per action component (one value = all); "
                             "Sigma = diag(sigma^2)")
                 ->delimiter(',')
                 ->default_str("1"));
  continuous(app->add_flag("--diagonal-gain", f->diagonal_gain,
                           "K = diag(theta) instead of a full gain"));
  continuous(AddChoice(app, "--policy", f->policy,
                       "linear (a ~ N(K s, Sigma)) | rbf (a ~ N(w^T phi(s), sigma^2), eq. 5.8, "
                       "scalar action)",
                       {"linear", "rbf"}));
  continuous(app->add_option("--rbf-centres", f->rbf_centres,
                             absl::StrCat("--policy rbf: centres per state dimension on a grid "
                                          "over the data's range (default ",
                                          continuous_defaults.rbf.centres_per_dim, ")")));
  continuous(app->add_option("--rbf-width", f->rbf_width,
                             "--policy rbf: delta of exp(-delta ||s - c||^2) (default 0 = "
                             "1 / (2 h^2), h the largest grid spacing)"));
  continuous(app->add_flag("--rbf-bias", f->rbf_bias, "--policy rbf: add a constant feature"));
  continuous(app->add_option("--bc-ridge", f->bc_ridge,
                             absl::StrCat("ridge of the closed-form policy fit (default ",
                                          continuous_defaults.bc_ridge, ")")));
  continuous(app->add_option("--value-neighbors", f->value_neighbors,
                             absl::StrCat("neighbours of the V estimate (shaping step; default ",
                                          continuous_defaults.value_neighbors, ")")));
  continuous(app->add_option("--value-bandwidth", f->value_bandwidth,
                             "kernel bandwidth of the V estimate (default 0 = "
                             "--value-bandwidth-rule)"));
  continuous(AddChoice(app, "--value-bandwidth-rule", f->value_bandwidth_rule,
                       "V estimate bandwidth when --value-bandwidth is 0: adaptive (each "
                       "sample's k-th neighbour distance) | median (one h, the median of "
                       "those) | scale (Silverman's rule on the states' std)",
                       {"adaptive", "median", "scale"}));
  continuous(AddChoice(app, "--value-estimator", f->value_estimator,
                       "V estimate of the shaping step: kernel-importance (kernel x "
                       "pi(a_i|s_j)/pi(a_i|s_i)) | authors (pi(a_i|s_i) over the neighbours, "
                       "row-normalised, the thesis authors' estimator)",
                       {"kernel-importance", "authors"}));
  continuous(AddChoice(app, "--generalize", f->generalize,
                       "beyond the thesis (docs/algorithm.md): none (Alg. 4.1) | q-basis | "
                       "reward-basis (Q or R in a smooth RBF basis) | scaled-knn (the "
                       "extension's bandwidths from the data; default) | q-basis-scaled | "
                       "reward-basis-scaled",
                       {"none", "q-basis", "reward-basis", "scaled-knn", "q-basis-scaled",
                        "reward-basis-scaled"}));
  continuous(app->add_option("--basis-size", f->basis_size,
                             "RBF features of --generalize *-basis* (default 25)"));
  continuous(app->add_option("--holdout-folds", f->holdout_folds,
                             "folds of the held-out diagnostic (0 = off; default 2)"));
  continuous(AddChoice(app, "--absorbing-rule", f->absorbing_rule,
                       "reward of the transitions that end a terminated (done = 1) episode: "
                       "best (the absorbing state worth the model's maximum + margin x range, "
                       "every reward translated so it is 0) | authors (the thesis authors' "
                       "absorbing reward) | eco-r (the value ECO-R gives an absorbing sample) | "
                       "none",
                       {"best", "authors", "eco-r", "none"}));
  continuous(app->add_option("--absorbing-margin", f->absorbing_margin,
                             "--absorbing-rule best: r_abs = max + margin x range of the model "
                             "(default 1)"));
  continuous(app->add_option("--neighbors", f->neighbors,
                             absl::StrCat("kNN extension: neighbours k (default ",
                                          knn.num_neighbors, ")")));
  continuous(app->add_option("--state-bandwidth", f->state_bandwidth,
                             absl::StrCat("kNN extension: sigma_S (default ", knn.state_bandwidth,
                                          ")")));
  continuous(app->add_option("--action-bandwidth", f->action_bandwidth,
                             absl::StrCat("kNN extension: sigma_A (default ",
                                          knn.action_bandwidth, ")")));
  continuous(app->add_flag("--penalize", f->penalize,
                           "soft penalisation of sparse regions (5.3.3)"));
  continuous(app->add_option("--alpha", f->alpha,
                             absl::StrCat("penalisation: weight of the kNN reward in [0, 1] "
                                          "(default ",
                                          knn.penalty.alpha, ")")));
  continuous(app->add_option("--penalty-neighbors", f->penalty_neighbors,
                             absl::StrCat("penalisation: neighbours k_p (default ",
                                          knn.penalty.num_neighbors, ")")));
  continuous(app->add_option("--penalty-bandwidth", f->penalty_bandwidth,
                             absl::StrCat("penalisation: sigma_p (default ",
                                          knn.penalty.bandwidth, ")")));
  continuous(app->add_option("--max-samples", f->max_samples,
                             absl::StrCat("dense solver: refuse more samples than this (it is "
                                          "O(n^3); default ",
                                          continuous_defaults.max_samples, ")")));
}

std::string OtherDomainFlag(const SpecFlags& flags, bool continuous) {
  std::string name;
  Given(continuous ? flags.finite_only : flags.continuous_only, &name);
  return name;
}

absl::StatusOr<v1::JobSpec> BuildSpec(const SpecFlags& a, const v1::DatasetHeader& header,
                                      const std::string& domain_text) {
  const bool continuous = header.has_continuous();
  if (const std::string other = OtherDomainFlag(a, continuous); !other.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(other, " applies to ", continuous ? "finite " : "continuous ", domain_text,
                     " only",
                     other == "--unvisited-penalty" ? " (continuous: --penalize)" : ""));
  }
  v1::JobSpec spec;
  if (continuous) {
    const int32_t action_dim = header.continuous().action_dim();
    if (a.policy == "rbf") {
      if (a.diagonal_gain) {
        return absl::InvalidArgumentError(
            "--diagonal-gain (gain): applies to --policy linear only");
      }
      if (a.sigma.size() > 1) {
        return absl::InvalidArgumentError(
            "--sigma (covariance): the RBF policy (eq. 5.8) has a scalar action: give one value");
      }
      CRIRL_RETURN_IF_ERROR(RefuseZero("--rbf-centres", "rbf.centres_per_dim",
                                       a.rbf_centres == 0, ">= 1"));
      v1::GaussianRbfPolicySpec* g = spec.mutable_gaussian_rbf();
      if (!a.sigma.empty()) {
        CRIRL_RETURN_IF_ERROR(RefuseZero("--sigma", "covariance", a.sigma[0] == 0.0, "> 0"));
        g->set_sigma(a.sigma[0]);
      }
      if (a.rbf_centres) g->set_centres_per_dim(*a.rbf_centres);
      if (a.rbf_width) g->set_width(*a.rbf_width);  // 0 = the grid default, both ways
      g->set_bias(a.rbf_bias);
    } else {
      if (a.rbf_centres || a.rbf_width || a.rbf_bias) {
        return absl::InvalidArgumentError(
            "--rbf-centres, --rbf-width and --rbf-bias apply to --policy rbf only");
      }
      v1::GaussianLinearPolicySpec* g = spec.mutable_gaussian_linear();
      if (!a.sigma.empty()) {
        if (a.sigma.size() != 1 && static_cast<int32_t>(a.sigma.size()) != action_dim) {
          return absl::InvalidArgumentError(absl::StrCat(
              "--sigma: ", a.sigma.size(), " values, but the data has action_dim = ", action_dim,
              " (give one value for every component, or one per component)"));
        }
        for (int32_t i = 0; i < action_dim; ++i) g->add_sigma(a.sigma[a.sigma.size() == 1 ? 0 : i]);
      }
      g->set_diagonal(a.diagonal_gain);
    }
    if (a.l2 && a.bc_ridge) {
      return absl::InvalidArgumentError("--l2 and --bc-ridge set the same ridge: give one");
    }
    if (a.bc_ridge) spec.set_bc_l2(*a.bc_ridge);
    CRIRL_RETURN_IF_ERROR(RefuseZero("--neighbors", "num_neighbors", a.neighbors == 0, ">= 1"));
    CRIRL_RETURN_IF_ERROR(RefuseZero("--penalty-neighbors", "penalty.num_neighbors",
                                     a.penalty_neighbors == 0, ">= 1"));
    CRIRL_RETURN_IF_ERROR(
        RefuseZero("--state-bandwidth", "state_bandwidth", a.state_bandwidth == 0.0, "> 0"));
    CRIRL_RETURN_IF_ERROR(
        RefuseZero("--action-bandwidth", "action_bandwidth", a.action_bandwidth == 0.0, "> 0"));
    CRIRL_RETURN_IF_ERROR(RefuseZero("--penalty-bandwidth", "penalty.bandwidth",
                                     a.penalty_bandwidth == 0.0, "> 0"));
    if (a.neighbors || a.state_bandwidth || a.action_bandwidth || a.penalize || a.alpha ||
        a.penalty_neighbors || a.penalty_bandwidth) {
      v1::KnnRewardSpec* k = spec.mutable_knn();
      if (a.neighbors) k->set_neighbors(*a.neighbors);
      if (a.state_bandwidth) k->set_state_bandwidth(*a.state_bandwidth);
      if (a.action_bandwidth) k->set_action_bandwidth(*a.action_bandwidth);
      k->set_penalize(a.penalize);
      if (a.alpha) k->set_alpha(*a.alpha);  // presence: 0 is alpha 0
      if (a.penalty_neighbors) k->set_penalty_neighbors(*a.penalty_neighbors);
      if (a.penalty_bandwidth) k->set_penalty_bandwidth(*a.penalty_bandwidth);
    }
    for (const CLI::Option* option : a.continuous_only) {
      if (option->count() == 0) continue;
      const std::string name = option->get_name();
      if (name == "--value-estimator") {
        CRIRL_RETURN_IF_ERROR(SetChoice(name, a.value_estimator, ParseValueEstimator,
                                        ValueEstimatorName, &v1::JobSpec::set_value_estimator,
                                        &spec));
      } else if (name == "--generalize") {
        CRIRL_RETURN_IF_ERROR(SetChoice(name, a.generalize, ParseGeneralization,
                                        GeneralizationName, &v1::JobSpec::set_generalize, &spec));
      } else if (name == "--absorbing-rule") {
        CRIRL_RETURN_IF_ERROR(SetChoice(name, a.absorbing_rule, ParseAbsorbingRule,
                                        AbsorbingRuleName, &v1::JobSpec::set_absorbing_rule,
                                        &spec));
      } else if (name == "--value-bandwidth-rule") {
        CRIRL_RETURN_IF_ERROR(SetChoice(name, a.value_bandwidth_rule, ParseValueBandwidthRule,
                                        ValueBandwidthRuleName,
                                        &v1::JobSpec::set_value_bandwidth_rule, &spec));
      }
    }
    if (a.value_neighbors) spec.set_value_neighbors(*a.value_neighbors);
    if (a.value_bandwidth) spec.set_value_bandwidth(*a.value_bandwidth);
    if (a.max_samples) spec.set_max_samples(*a.max_samples);
    if (a.absorbing_margin) spec.set_absorbing_margin(*a.absorbing_margin);
    if (a.basis_size) spec.set_basis_size(*a.basis_size);
    if (a.holdout_folds) spec.set_holdout_folds(*a.holdout_folds);
  } else {
    spec.mutable_boltzmann()->set_eps(a.eps);
    for (const CLI::Option* option : a.finite_only) {
      if (option->count() > 0 && option->get_name() == "--occupancy") {
        CRIRL_RETURN_IF_ERROR(SetChoice("--occupancy", a.occupancy, ParseOccupancyEstimator,
                                        OccupancyEstimatorName, &v1::JobSpec::set_occupancy,
                                        &spec));
      }
    }
    if (a.unvisited_penalty) spec.set_unvisited_penalty(*a.unvisited_penalty);
  }
  if (a.l2) spec.set_bc_l2(*a.l2);
  if (!a.theta.empty()) {
    CRIRL_ASSIGN_OR_RETURN(const Vector theta, formats::ReadTheta(a.theta));
    spec.mutable_theta()->Add(theta.data(), theta.data() + theta.size());
  }
  CRIRL_RETURN_IF_ERROR(SetChoice("--eco-r", a.eco_r, ParseEcoRMode, EcoRModeName,
                                  &v1::JobSpec::set_eco_r_mode, &spec));
  CRIRL_RETURN_IF_ERROR(SetChoice("--criterion", a.criterion, ParseCriterion, CriterionName,
                                  &v1::JobSpec::set_criterion, &spec));
  CRIRL_RETURN_IF_ERROR(SetChoice("--solver", a.solver, ParseSolverPath, SolverPathName,
                                  &v1::JobSpec::set_solver, &spec));
  if (a.sdp_epsilon) spec.set_sdp_epsilon(*a.sdp_epsilon);
  CRIRL_RETURN_IF_ERROR(RefuseZero("--eco-q-tolerance", "eco_q.relative_tolerance",
                                   a.eco_q_tolerance == 0.0, "in (0, 1)"));
  CRIRL_RETURN_IF_ERROR(RefuseZero("--eco-r-tolerance", "eco_r.relative_tolerance",
                                   a.eco_r_tolerance == 0.0, "in (0, 1)"));
  if (a.eco_q_tolerance) spec.set_eco_q_tolerance(*a.eco_q_tolerance);
  if (a.eco_r_tolerance) spec.set_eco_r_tolerance(*a.eco_r_tolerance);
  if (a.definiteness_ratio) spec.set_definiteness_ratio(*a.definiteness_ratio);
  if (a.bootstrap) spec.set_bootstrap_replicates(*a.bootstrap);
  if (a.bootstrap_level) spec.set_bootstrap_level(*a.bootstrap_level);
  spec.set_seed(a.seed);
  return spec;
}

absl::StatusOr<convert::JobOptions> ResolveSpecFlags(const SpecFlags& flags,
                                                     const v1::DatasetHeader& header,
                                                     FieldNames names,
                                                     const std::string& domain_text) {
  CRIRL_ASSIGN_OR_RETURN(const v1::JobSpec spec, BuildSpec(flags, header, domain_text));
  absl::StatusOr<convert::JobOptions> options = convert::ToJobOptions(spec, header);
  if (!options.ok()) return NameSpecFlag(options.status(), names);
  return options;
}

// ---------------------------------------------------------------- naming

namespace {

// (wire field, flag, core option) of every flag that sets a JobSpec field:
// longest wire prefix first.
struct SpecField {
  std::string_view wire, flag, core;
};
constexpr SpecField kSpecFields[] = {
    {"spec.gaussian_linear.sigma", "--sigma", "covariance"},
    {"spec.gaussian_rbf.centres_per_dim", "--rbf-centres", "rbf.centres_per_dim"},
    {"spec.gaussian_rbf.width", "--rbf-width", "rbf.width"},
    {"spec.gaussian_rbf.sigma", "--sigma", "covariance"},
    {"spec.gaussian_rbf", "--policy", "policy"},
    {"spec.knn.neighbors", "--neighbors", "num_neighbors"},
    {"spec.knn.state_bandwidth", "--state-bandwidth", "state_bandwidth"},
    {"spec.knn.action_bandwidth", "--action-bandwidth", "action_bandwidth"},
    {"spec.knn.alpha", "--alpha", "penalty.alpha"},
    {"spec.knn.penalty_neighbors", "--penalty-neighbors", "penalty.num_neighbors"},
    {"spec.knn.penalty_bandwidth", "--penalty-bandwidth", "penalty.bandwidth"},
    {"spec.boltzmann.eps", "--eps", "eps"},
    {"spec.theta", "--theta", "theta"},
    {"spec.bc_l2", "--l2", "bc.l2"},
    {"spec.eco_q_tolerance", "--eco-q-tolerance", "eco_q.relative_tolerance"},
    {"spec.eco_r_tolerance", "--eco-r-tolerance", "eco_r.relative_tolerance"},
    {"spec.eco_r_mode", "--eco-r", "eco_r.mode"},
    {"spec.criterion", "--criterion", "selection.criterion"},
    {"spec.definiteness_ratio", "--definiteness-ratio", "selection.definiteness_ratio"},
    {"spec.unvisited_penalty", "--unvisited-penalty", "completion.unvisited_penalty"},
    {"spec.sdp_epsilon", "--sdp-epsilon", "selection.sdp"},
    {"spec.occupancy", "--occupancy", "occupancy"},
    {"spec.value_estimator", "--value-estimator", "value_estimator"},
    {"spec.value_neighbors", "--value-neighbors", "value_neighbors"},
    {"spec.value_bandwidth_rule", "--value-bandwidth-rule", "value_bandwidth_rule"},
    {"spec.value_bandwidth", "--value-bandwidth", "value_bandwidth"},
    {"spec.max_samples", "--max-samples", "max_samples"},
    {"spec.absorbing_rule", "--absorbing-rule", "absorbing.rule"},
    {"spec.absorbing_margin", "--absorbing-margin", "absorbing.margin"},
    {"spec.generalize", "--generalize", "generalize"},
    {"spec.basis_size", "--basis-size", "generalize.basis_size"},
    {"spec.holdout_folds", "--holdout-folds", "holdout.folds"},
    {"spec.bootstrap_replicates", "--bootstrap", "bootstrap.replicates"},
    {"spec.bootstrap_level", "--bootstrap-level", "bootstrap.level"}};

}  // namespace

absl::Status NameSpecFlag(const absl::Status& st, FieldNames names) {
  const std::string message(st.message());
  for (const SpecField& f : kSpecFields) {
    if (message.rfind(f.wire, 0) == 0) {
      const std::string_view field = names == FieldNames::kWire ? f.wire : f.core;
      return absl::Status(st.code(), absl::StrCat(std::string(f.flag), " (", std::string(field), ")",
                                                  message.substr(f.wire.size())));
    }
  }
  // "spec.knn: num_neighbors: ..." / "spec: ...": the core's option names.
  for (const std::string_view prefix : {std::string_view("spec.knn: "), std::string_view("spec: ")}) {
    if (message.rfind(prefix, 0) == 0) {
      const absl::Status inner =
          NameTheFlag(absl::Status(st.code(), message.substr(prefix.size())));
      return names == FieldNames::kCore
                 ? inner
                 : absl::Status(st.code(), absl::StrCat(std::string(prefix), inner.message()));
    }
  }
  return NameTheFlag(st);
}

// Option errors name ContinuousCrIrlOptions / CrIrlOptions fields
// ("state_bandwidth: ..."); say which flag sets the field, so the user knows
// what to change.
absl::Status NameTheFlag(const absl::Status& st) {
  // The core's option names -> flags; "rbf.width" is a part of
  // "spec.gaussian_rbf.width", so the wire fields go first (below).
  static constexpr std::pair<std::string_view, std::string_view> kCoreFlags[] = {
      {"header.finite.state_features", "--features"},
      {"covariance", "--sigma"},
      {"policy", "--policy"},
      {"gain", "--diagonal-gain"},
      {"rbf.centres_per_dim", "--rbf-centres"},
      {"rbf.width", "--rbf-width"},
      {"theta", "--theta"},
      {"bc_ridge", "--bc-ridge"},
      {"eco_q.relative_tolerance", "--eco-q-tolerance"},
      {"eco_r.mode", "--eco-r"},
      {"eco_r.relative_tolerance", "--eco-r-tolerance"},
      {"value_neighbors", "--value-neighbors"},
      {"value_bandwidth_rule", "--value-bandwidth-rule"},
      {"value_bandwidth", "--value-bandwidth"},
      {"value_estimator", "--value-estimator"},
      {"absorbing.rule", "--absorbing-rule"},
      {"absorbing.margin", "--absorbing-margin"},
      {"generalize.basis_size", "--basis-size"},
      {"generalize", "--generalize"},
      {"holdout.folds", "--holdout-folds"},
      {"selection.criterion", "--criterion"},
      {"selection.definiteness_ratio", "--definiteness-ratio"},
      {"selection.sdp", "--sdp-epsilon"},
      {"solver", "--solver"},
      {"num_neighbors", "--neighbors"},
      {"state_bandwidth", "--state-bandwidth"},
      {"action_bandwidth", "--action-bandwidth"},
      {"penalty.alpha", "--alpha"},
      {"penalty.bandwidth", "--penalty-bandwidth"},
      {"penalty.num_neighbors", "--penalty-neighbors"},
      {"max_samples", "--max-samples"},
      {"bootstrap.replicates", "--bootstrap"},
      {"bootstrap.level", "--bootstrap-level"}};
  // The wire fields a failed job's message names (convert::ForClient), in
  // the order of its table, each with the flag that sets it; then the core's.
  static const std::vector<std::pair<std::string_view, std::string_view>> kFlags = [] {
    std::vector<std::pair<std::string_view, std::string_view>> flags;
    for (const convert::CoreOptionField& field : convert::CoreOptionFields()) {
      const SpecField* f = std::find_if(std::begin(kSpecFields), std::end(kSpecFields),
                                        [&](const SpecField& f) { return f.wire == field.spec_field; });
      if (f != std::end(kSpecFields)) flags.emplace_back(f->wire, f->flag);
    }
    flags.insert(flags.end(), std::begin(kCoreFlags), std::end(kCoreFlags));
    return flags;
  }();
  // Advice inside a message ("loosen eco_q.relative_tolerance") names the
  // flag too; only dotted option paths, which no prose word matches.
  std::string text(st.message().data(), st.message().size());
  const size_t colon = text.find(": ");
  for (const auto& [name, flag] : kFlags) {
    if (name.find('.') == std::string_view::npos) continue;
    const size_t from = colon == std::string::npos ? 0 : colon + 2;
    for (size_t at = text.find(name, from); at != std::string::npos;
         at = text.find(name, at + flag.size())) {
      text.replace(at, name.size(), flag);
    }
  }
  if (colon != std::string::npos) {
    const std::string field = text.substr(0, colon);
    for (const auto& [name, flag] : kFlags) {
      if (name == field) {
        return absl::Status(st.code(), absl::StrCat(std::string(flag), " (", field,
                                                    "): ", text.substr(colon + 2)));
      }
    }
  }
  return absl::Status(st.code(), text);
}

}  // namespace crirl::cli
