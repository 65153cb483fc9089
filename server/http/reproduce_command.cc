#include "server/http/reproduce_command.h"

#include <algorithm>
#include <charconv>
#include <map>

#include <google/protobuf/descriptor.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"

namespace crirl::http {
namespace {

std::string Number(double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, end) : absl::StrCat(v);
}

// CRITERION_TR_HEU of enum Criterion -> "tr-heu" (the flag's spelling).
std::string FlagValue(const google::protobuf::EnumDescriptor* type, int value) {
  const google::protobuf::EnumValueDescriptor* v = type->FindValueByNumber(value);
  if (v == nullptr) return absl::StrCat(value);
  std::string name = v->name();
  // The value prefix is the enum's name in UPPER_SNAKE_CASE.
  std::string prefix;
  for (char c : type->name()) {
    if (absl::ascii_isupper(c) && !prefix.empty()) prefix += '_';
    prefix += absl::ascii_toupper(c);
  }
  prefix += '_';
  if (name.rfind(prefix, 0) == 0) name = name.substr(prefix.size());
  name = absl::AsciiStrToLower(name);
  std::replace(name.begin(), name.end(), '_', '-');
  return name;
}

}  // namespace

std::string ShellQuote(const std::string& text) {
  const bool plain = !text.empty() && std::all_of(text.begin(), text.end(), [](char c) {
    return absl::ascii_isalnum(c) || std::string_view("_./:=@%+,-").find(c) != std::string_view::npos;
  });
  if (plain) return text;
  return absl::StrCat("'", absl::StrReplaceAll(text, {{"'", "'\\''"}}), "'");
}

ReproduceCommand ReproduceCommandOf(const v1::JobSpec& spec, const std::string& server) {
  ReproduceCommand out;
  std::vector<std::string> args = {"crirl", "submit"};
  auto flag = [&](const std::string& name, const std::string& value) {
    args.push_back(name);
    args.push_back(ShellQuote(value));
  };
  auto choice = [&](const std::string& name, const google::protobuf::EnumDescriptor* type,
                    int value) {
    if (value != 0) flag(name, FlagValue(type, value));
  };
  if (!server.empty()) flag("--server", server);
  flag("--dataset", spec.dataset_id());
  switch (spec.policy_case()) {
    case v1::JobSpec::kBoltzmann:
      flag("--eps", Number(spec.boltzmann().eps()));
      break;
    case v1::JobSpec::kGaussianLinear: {
      const auto& g = spec.gaussian_linear();
      const auto& s = g.sigma();
      if (!s.empty()) {
        const bool same = std::all_of(s.begin(), s.end(), [&](double v) { return v == s[0]; });
        args.push_back("--sigma");
        for (int i = 0; i < (same ? 1 : s.size()); ++i) args.push_back(Number(s[i]));
      }
      if (g.diagonal()) args.push_back("--diagonal-gain");
      break;
    }
    case v1::JobSpec::kGaussianRbf: {
      const auto& g = spec.gaussian_rbf();
      flag("--policy", "rbf");
      if (g.sigma() != 0) flag("--sigma", Number(g.sigma()));
      if (g.centres_per_dim() != 0) flag("--rbf-centres", absl::StrCat(g.centres_per_dim()));
      if (g.width() != 0) flag("--rbf-width", Number(g.width()));
      if (g.bias()) args.push_back("--rbf-bias");
      break;
    }
    default:
      break;
  }
  if (spec.has_bc_l2()) flag("--l2", Number(spec.bc_l2()));
  choice("--eco-r", v1::EcoRMode_descriptor(), spec.eco_r_mode());
  choice("--criterion", v1::Criterion_descriptor(), spec.criterion());
  choice("--solver", v1::SolverPath_descriptor(), spec.solver());
  if (spec.has_sdp_epsilon()) flag("--sdp-epsilon", Number(spec.sdp_epsilon()));
  if (spec.eco_q_tolerance() != 0) flag("--eco-q-tolerance", Number(spec.eco_q_tolerance()));
  if (spec.eco_r_tolerance() != 0) flag("--eco-r-tolerance", Number(spec.eco_r_tolerance()));
  if (spec.has_definiteness_ratio()) {
    flag("--definiteness-ratio", Number(spec.definiteness_ratio()));
  }
  if (spec.has_unvisited_penalty()) flag("--unvisited-penalty", Number(spec.unvisited_penalty()));
  choice("--occupancy", v1::OccupancyEstimator_descriptor(), spec.occupancy());
  if (spec.has_knn()) {
    const v1::KnnRewardSpec& k = spec.knn();
    if (k.neighbors() != 0) flag("--neighbors", absl::StrCat(k.neighbors()));
    if (k.state_bandwidth() != 0) flag("--state-bandwidth", Number(k.state_bandwidth()));
    if (k.action_bandwidth() != 0) flag("--action-bandwidth", Number(k.action_bandwidth()));
    if (k.penalize()) args.push_back("--penalize");
    if (k.has_alpha()) flag("--alpha", Number(k.alpha()));
    if (k.penalty_neighbors() != 0) flag("--penalty-neighbors", absl::StrCat(k.penalty_neighbors()));
    if (k.penalty_bandwidth() != 0) flag("--penalty-bandwidth", Number(k.penalty_bandwidth()));
  }
  choice("--value-estimator", v1::ValueEstimator_descriptor(), spec.value_estimator());
  if (spec.has_value_neighbors()) flag("--value-neighbors", absl::StrCat(spec.value_neighbors()));
  if (spec.has_value_bandwidth()) flag("--value-bandwidth", Number(spec.value_bandwidth()));
  choice("--value-bandwidth-rule", v1::ValueBandwidthRule_descriptor(),
         spec.value_bandwidth_rule());
  if (spec.has_max_samples()) flag("--max-samples", absl::StrCat(spec.max_samples()));
  choice("--absorbing-rule", v1::AbsorbingRule_descriptor(), spec.absorbing_rule());
  if (spec.has_absorbing_margin()) flag("--absorbing-margin", Number(spec.absorbing_margin()));
  choice("--generalize", v1::Generalization_descriptor(), spec.generalize());
  if (spec.has_basis_size()) flag("--basis-size", absl::StrCat(spec.basis_size()));
  if (spec.has_holdout_folds()) flag("--holdout-folds", absl::StrCat(spec.holdout_folds()));
  if (spec.seed() != 0) flag("--seed", absl::StrCat(spec.seed()));
  // Sorted, so the line is the same for the same spec.
  const std::map<std::string, std::string> labels(spec.labels().begin(), spec.labels().end());
  for (const auto& [key, value] : labels) flag("--label", absl::StrCat(key, "=", value));
  if (spec.theta_size() > 0) {
    flag("--theta", "theta.csv");
    out.notes.push_back(absl::StrCat("theta.csv: the job's ", spec.theta_size(),
                                     " theta values, one per line (in the result JSON's "
                                     "\"theta\")"));
  }
  for (size_t i = 0; i < args.size(); ++i) absl::StrAppend(&out.line, i ? " " : "", args[i]);
  return out;
}

}  // namespace crirl::http
