#include "core/formats/reward_model_json.h"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/formats/json_values.h"
#include "core/formats/result_json.h"

namespace crirl::formats {
namespace {

using Json = nlohmann::json;

absl::string_view Av(std::string_view s) { return absl::string_view(s.data(), s.size()); }

absl::Status PathError(std::string_view path, std::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(Av(path), ": ", Av(what)));
}

std::string Child(std::string_view path, std::string_view key) {
  return absl::StrCat(Av(path), ".", Av(key));
}

std::string Element(std::string_view path, size_t index) {
  return absl::StrCat(Av(path), "[", index, "]");
}

// How a value is described in "expected X, got Y".
std::string Describe(const Json& value) {
  if (value.is_number_float()) return "a non-integer number";
  if (value.is_number()) return "an integer";
  return absl::StrCat(value.type_name());
}

absl::StatusOr<const Json*> Member(const Json& object, std::string_view path,
                                   std::string_view key) {
  const auto it = object.find(std::string(key));
  if (it == object.end()) return PathError(Child(path, key), "missing");
  return &*it;
}

absl::Status ExpectObject(const Json& value, std::string_view path) {
  if (!value.is_object()) {
    return PathError(path, absl::StrCat("expected an object, got ", Describe(value)));
  }
  return absl::OkStatus();
}

absl::StatusOr<double> Finite(const Json& value, std::string_view path) {
  if (!value.is_number()) {
    return PathError(path, absl::StrCat("expected a number, got ", Describe(value)));
  }
  const double number = value.get<double>();
  // The parser turns an overflowing literal such as 1e400 into infinity.
  if (!std::isfinite(number)) return PathError(path, "must be finite");
  return number;
}

absl::StatusOr<double> Positive(const Json& value, std::string_view path) {
  CRIRL_ASSIGN_OR_RETURN(const double number, Finite(value, path));
  if (!(number > 0.0)) return PathError(path, absl::StrCat("must be > 0, got ", number));
  return number;
}

absl::StatusOr<int32_t> Int32AtLeast(const Json& value, std::string_view path, int32_t min) {
  if (!value.is_number_integer()) {
    return PathError(path, absl::StrCat("expected an integer, got ", Describe(value)));
  }
  // Unsigned JSON integers above INT64_MAX would wrap in get<int64_t>().
  const bool too_big = value.is_number_unsigned()
                           ? value.get<uint64_t>() > static_cast<uint64_t>(
                                                         std::numeric_limits<int32_t>::max())
                           : value.get<int64_t>() > std::numeric_limits<int32_t>::max();
  if (too_big) return PathError(path, "is out of range for a 32-bit integer");
  const int64_t number = value.get<int64_t>();
  if (number < min) return PathError(path, absl::StrCat("must be >= ", min, ", got ", number));
  return static_cast<int32_t>(number);
}

absl::StatusOr<bool> Boolean(const Json& value, std::string_view path) {
  if (!value.is_boolean()) {
    return PathError(path, absl::StrCat("expected true or false, got ", Describe(value)));
  }
  return value.get<bool>();
}

// An array of `rows` (or any number when rows < 0) arrays of `cols` finite
// numbers; `cols_name` says where `cols` comes from.
absl::StatusOr<Matrix> Rows(const Json& value, std::string_view path, int64_t rows,
                            std::string_view rows_name, int32_t cols,
                            std::string_view cols_name) {
  if (!value.is_array()) {
    return PathError(path, absl::StrCat("expected an array of arrays, got ", Describe(value)));
  }
  if (rows >= 0 && static_cast<int64_t>(value.size()) != rows) {
    return PathError(path, absl::StrCat(value.size(), " rows, expected ", rows, " (",
                                        Av(rows_name), ")"));
  }
  if (value.empty()) return PathError(path, "has no rows; a model needs at least one support pair");
  Matrix out(static_cast<Eigen::Index>(value.size()), cols);
  for (size_t i = 0; i < value.size(); ++i) {
    const Json& row = value[i];
    const std::string row_path = Element(path, i);
    if (!row.is_array()) {
      return PathError(row_path, absl::StrCat("expected an array, got ", Describe(row)));
    }
    if (static_cast<int64_t>(row.size()) != cols) {
      return PathError(row_path, absl::StrCat(row.size(), " values, expected ", Av(cols_name),
                                              " = ", cols));
    }
    for (size_t j = 0; j < row.size(); ++j) {
      CRIRL_ASSIGN_OR_RETURN(out(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)),
                             Finite(row[j], Element(row_path, j)));
    }
  }
  return out;
}

}  // namespace

Json RewardModelToJson(const KnnRewardModel& model) {
  const KnnRewardOptions& o = model.options();
  Json j;
  j["format"] = std::string(kRewardModelFormat);
  j["state_dim"] = model.state_dim();
  j["action_dim"] = model.action_dim();
  j["support_states"] = MatrixToJson(model.support_states());
  j["support_actions"] = MatrixToJson(model.support_actions());
  j["values"] = VectorToJson(model.rewards());
  j["kernel"] = {{"num_neighbors", o.num_neighbors},
                 {"state_bandwidth", o.state_bandwidth},
                 {"action_bandwidth", o.action_bandwidth}};
  j["penalty"] = {{"enabled", o.penalty.enabled},
                  {"alpha", o.penalty.alpha},
                  {"bandwidth", o.penalty.bandwidth},
                  {"num_neighbors", o.penalty.num_neighbors}};
  if (model.terminal().has_value()) {
    const KnnTerminalRewards& t = *model.terminal();
    j["terminal"] = {{"continuing_offset", t.continuing_offset},
                     {"absorbing_constant", t.absorbing_constant},
                     {"absorbing_replaces_pair_reward", t.absorbing_replaces_pair_reward}};
    if (t.other_terminal_constant.has_value()) {
      j["terminal"]["other_terminal_constant"] = *t.other_terminal_constant;
    }
  }
  return j;
}

absl::StatusOr<KnnRewardModel> RewardModelFromJson(const Json& json, std::string_view path) {
  CRIRL_RETURN_IF_ERROR(ExpectObject(json, path));
  {
    const std::string format_path = Child(path, "format");
    CRIRL_ASSIGN_OR_RETURN(const Json* format, Member(json, path, "format"));
    if (!format->is_string() || format->get<std::string>() != kRewardModelFormat) {
      return PathError(format_path, absl::StrCat("expected \"", Av(kRewardModelFormat),
                                                 "\", got ", format->dump()));
    }
  }
  CRIRL_ASSIGN_OR_RETURN(const Json* state_dim_json, Member(json, path, "state_dim"));
  CRIRL_ASSIGN_OR_RETURN(const int32_t state_dim,
                         Int32AtLeast(*state_dim_json, Child(path, "state_dim"), 1));
  CRIRL_ASSIGN_OR_RETURN(const Json* action_dim_json, Member(json, path, "action_dim"));
  CRIRL_ASSIGN_OR_RETURN(const int32_t action_dim,
                         Int32AtLeast(*action_dim_json, Child(path, "action_dim"), 1));

  CRIRL_ASSIGN_OR_RETURN(const Json* states_json, Member(json, path, "support_states"));
  CRIRL_ASSIGN_OR_RETURN(Matrix states, Rows(*states_json, Child(path, "support_states"), -1, "",
                                             state_dim, "state_dim"));
  const int64_t n = states.rows();
  const std::string rows_name = absl::StrCat("the rows of ", Av(path), ".support_states");
  CRIRL_ASSIGN_OR_RETURN(const Json* actions_json, Member(json, path, "support_actions"));
  CRIRL_ASSIGN_OR_RETURN(Matrix actions, Rows(*actions_json, Child(path, "support_actions"), n,
                                              rows_name, action_dim, "action_dim"));

  const std::string values_path = Child(path, "values");
  CRIRL_ASSIGN_OR_RETURN(const Json* values_json, Member(json, path, "values"));
  if (!values_json->is_array()) {
    return PathError(values_path,
                     absl::StrCat("expected an array of numbers, got ", Describe(*values_json)));
  }
  if (static_cast<int64_t>(values_json->size()) != n) {
    return PathError(values_path,
                     absl::StrCat(values_json->size(), " values, expected ", n, " (", rows_name,
                                  ")"));
  }
  Vector values(n);
  for (int64_t i = 0; i < n; ++i) {
    CRIRL_ASSIGN_OR_RETURN(values(i), Finite((*values_json)[static_cast<size_t>(i)],
                                             Element(values_path, static_cast<size_t>(i))));
  }

  KnnRewardOptions options;
  {
    const std::string kernel_path = Child(path, "kernel");
    CRIRL_ASSIGN_OR_RETURN(const Json* kernel, Member(json, path, "kernel"));
    CRIRL_RETURN_IF_ERROR(ExpectObject(*kernel, kernel_path));
    CRIRL_ASSIGN_OR_RETURN(const Json* k, Member(*kernel, kernel_path, "num_neighbors"));
    CRIRL_ASSIGN_OR_RETURN(options.num_neighbors,
                           Int32AtLeast(*k, Child(kernel_path, "num_neighbors"), 1));
    CRIRL_ASSIGN_OR_RETURN(const Json* sigma_s, Member(*kernel, kernel_path, "state_bandwidth"));
    CRIRL_ASSIGN_OR_RETURN(options.state_bandwidth,
                           Positive(*sigma_s, Child(kernel_path, "state_bandwidth")));
    CRIRL_ASSIGN_OR_RETURN(const Json* sigma_a, Member(*kernel, kernel_path, "action_bandwidth"));
    CRIRL_ASSIGN_OR_RETURN(options.action_bandwidth,
                           Positive(*sigma_a, Child(kernel_path, "action_bandwidth")));
  }
  {
    const std::string penalty_path = Child(path, "penalty");
    CRIRL_ASSIGN_OR_RETURN(const Json* penalty, Member(json, path, "penalty"));
    CRIRL_RETURN_IF_ERROR(ExpectObject(*penalty, penalty_path));
    CRIRL_ASSIGN_OR_RETURN(const Json* enabled, Member(*penalty, penalty_path, "enabled"));
    CRIRL_ASSIGN_OR_RETURN(options.penalty.enabled,
                           Boolean(*enabled, Child(penalty_path, "enabled")));
    const std::string alpha_path = Child(penalty_path, "alpha");
    CRIRL_ASSIGN_OR_RETURN(const Json* alpha, Member(*penalty, penalty_path, "alpha"));
    CRIRL_ASSIGN_OR_RETURN(options.penalty.alpha, Finite(*alpha, alpha_path));
    if (!(options.penalty.alpha >= 0.0 && options.penalty.alpha <= 1.0)) {
      return PathError(alpha_path, absl::StrCat("must be in [0, 1], got ", options.penalty.alpha));
    }
    CRIRL_ASSIGN_OR_RETURN(const Json* sigma_p, Member(*penalty, penalty_path, "bandwidth"));
    CRIRL_ASSIGN_OR_RETURN(options.penalty.bandwidth,
                           Positive(*sigma_p, Child(penalty_path, "bandwidth")));
    CRIRL_ASSIGN_OR_RETURN(const Json* k_p, Member(*penalty, penalty_path, "num_neighbors"));
    CRIRL_ASSIGN_OR_RETURN(options.penalty.num_neighbors,
                           Int32AtLeast(*k_p, Child(penalty_path, "num_neighbors"), 1));
  }

  // Optional (issue 23): models written before it have no "terminal".
  std::optional<KnnTerminalRewards> terminal;
  if (const auto it = json.find("terminal"); it != json.end()) {
    const std::string terminal_path = Child(path, "terminal");
    CRIRL_RETURN_IF_ERROR(ExpectObject(*it, terminal_path));
    KnnTerminalRewards t;
    CRIRL_ASSIGN_OR_RETURN(const Json* offset, Member(*it, terminal_path, "continuing_offset"));
    CRIRL_ASSIGN_OR_RETURN(t.continuing_offset,
                           Finite(*offset, Child(terminal_path, "continuing_offset")));
    CRIRL_ASSIGN_OR_RETURN(const Json* absorbing,
                           Member(*it, terminal_path, "absorbing_constant"));
    CRIRL_ASSIGN_OR_RETURN(t.absorbing_constant,
                           Finite(*absorbing, Child(terminal_path, "absorbing_constant")));
    CRIRL_ASSIGN_OR_RETURN(const Json* replaces,
                           Member(*it, terminal_path, "absorbing_replaces_pair_reward"));
    CRIRL_ASSIGN_OR_RETURN(
        t.absorbing_replaces_pair_reward,
        Boolean(*replaces, Child(terminal_path, "absorbing_replaces_pair_reward")));
    if (const auto other = it->find("other_terminal_constant"); other != it->end()) {
      CRIRL_ASSIGN_OR_RETURN(t.other_terminal_constant,
                             Finite(*other, Child(terminal_path, "other_terminal_constant")));
    }
    terminal = t;
  }

  absl::StatusOr<KnnRewardModel> model =
      KnnRewardModel::Create(std::move(states), std::move(actions), std::move(values), options);
  if (model.ok()) model = model->WithTerminal(terminal);
  if (!model.ok()) {
    // Everything Create checks was checked above; keep its message rooted
    // at the model should that ever change.
    return absl::Status(model.status().code(),
                        absl::StrCat(Av(path), ": ", model.status().message()));
  }
  return model;
}

absl::Status WriteRewardModelJson(const KnnRewardModel& model, const std::string& path) {
  return WriteJsonFile(RewardModelToJson(model), path);
}

namespace {

// The continuous "bootstrap" block of a result document (BootstrapToJson).
absl::StatusOr<BootstrapIntervals> SupportIntervalsFromJson(const Json& block,
                                                            Eigen::Index num_support) {
  CRIRL_RETURN_IF_ERROR(ExpectObject(block, "bootstrap"));
  CRIRL_ASSIGN_OR_RETURN(const Json* support, Member(block, "bootstrap", "support"));
  if (!support->is_array()) {
    return PathError("bootstrap.support",
                     absl::StrCat("expected an array, got ", Describe(*support)));
  }
  if (static_cast<Eigen::Index>(support->size()) != num_support) {
    return PathError("bootstrap.support",
                     absl::StrCat(support->size(), " entries, expected ", num_support,
                                  " (one per support point)"));
  }
  BootstrapIntervals b;
  if (const auto it = block.find("replicates"); it != block.end() && it->is_number_integer()) {
    b.replicates = it->get<int32_t>();
  }
  if (const auto it = block.find("level"); it != block.end() && it->is_number()) {
    b.level = it->get<double>();
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  b.lower = Vector::Constant(num_support, nan);
  b.upper = Vector::Constant(num_support, nan);
  b.visited = Vector::Constant(num_support, nan);
  for (Eigen::Index i = 0; i < num_support; ++i) {
    const std::string at = Element("bootstrap.support", static_cast<size_t>(i));
    const Json& entry = (*support)[static_cast<size_t>(i)];
    CRIRL_RETURN_IF_ERROR(ExpectObject(entry, at));
    for (auto [key, out] : {std::pair{"lower", &b.lower}, std::pair{"upper", &b.upper},
                            std::pair{"visited", &b.visited}}) {
      const auto it = entry.find(key);
      if (it == entry.end() || it->is_null()) continue;
      if (!it->is_number()) {
        return PathError(Child(at, key),
                         absl::StrCat("expected a number or null, got ", Describe(*it)));
      }
      (*out)(i) = it->get<double>();
    }
  }
  return b;
}

}  // namespace

absl::StatusOr<KnnRewardModel> ReadRewardModelJson(std::istream& in, std::string_view source) {
  CRIRL_ASSIGN_OR_RETURN(RewardModelFile file, ReadRewardModelFile(in, source));
  return std::move(file.model);
}

absl::StatusOr<RewardModelFile> ReadRewardModelFile(std::istream& in, std::string_view source) {
  Json document;
  try {
    document = Json::parse(in);
  } catch (const Json::exception& e) {
    // parse_error for bad syntax, out_of_range for a number literal beyond
    // a double (1e400). what() is "[json.exception.parse_error.101] parse
    // error at line L, column C: ..."; keep the part after the bracketed id.
    std::string_view what = e.what();
    if (const size_t close = what.find("] "); close != std::string_view::npos) {
      what.remove_prefix(close + 2);
    }
    return absl::InvalidArgumentError(absl::StrCat(Av(source), ": not valid JSON: ", Av(what)));
  }
  if (in.bad()) return absl::DataLossError(absl::StrCat(Av(source), ": read error"));

  absl::StatusOr<KnnRewardModel> model;
  const auto format = document.is_object() ? document.find("format") : document.end();
  const bool result_document = format != document.end() && format->is_string() &&
                               format->get<std::string>() == kContinuousResultFormat;
  if (result_document) {
    const auto member = document.find("model");
    model = member == document.end() ? PathError("model", "missing")
                                     : RewardModelFromJson(*member, "model");
  } else if (format != document.end() && format->is_string() &&
             format->get<std::string>() == kRewardModelFormat) {
    model = RewardModelFromJson(document, "model");
  } else {
    model = PathError(
        "format", absl::StrCat("expected \"", Av(kRewardModelFormat), "\" (a reward model) or \"",
                               Av(kContinuousResultFormat), "\" (a continuous result), got ",
                               format == document.end() ? std::string("no format")
                                                        : format->dump()));
  }
  const auto prefixed = [source](const absl::Status& st) {
    return absl::Status(st.code(), absl::StrCat(Av(source), ": ", st.message()));
  };
  if (!model.ok()) return prefixed(model.status());
  RewardModelFile file{*std::move(model), std::nullopt};
  if (result_document) {
    if (const auto block = document.find("bootstrap");
        block != document.end() && !block->is_null()) {
      absl::StatusOr<BootstrapIntervals> b =
          SupportIntervalsFromJson(*block, file.model.num_support());
      if (!b.ok()) return prefixed(b.status());
      file.bootstrap = *std::move(b);
    }
  }
  return file;
}

absl::StatusOr<KnnRewardModel> ReadRewardModelJson(const std::string& path) {
  CRIRL_ASSIGN_OR_RETURN(RewardModelFile file, ReadRewardModelFile(path));
  return std::move(file.model);
}

absl::StatusOr<RewardModelFile> ReadRewardModelFile(const std::string& path) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    return absl::NotFoundError(absl::StrCat("cannot open ", path, ": it is a directory"));
  }
  errno = 0;
  std::ifstream in(path, std::ios::in | std::ios::binary);
  if (!in.is_open()) {
    const int saved = errno;
    return absl::NotFoundError(
        absl::StrCat("cannot open ", path, ": ", saved != 0 ? std::strerror(saved) : "failed"));
  }
  return ReadRewardModelFile(in, path);
}

Json ContinuousSummaryToJson(const CrIrlSummary& s) {
  Json j = SummaryToJson(s);
  // SummaryToJson describes the finite domain's eps-Boltzmann policy; the
  // continuous solver fits the Gaussian linear policy a ~ N(K s, Sigma) or
  // the RBF policy of eq. (5.8), whose grid makes theta = w interpretable.
  j["policy"] = {{"model", s.policy_model.empty() ? std::string("gaussian-linear") : s.policy_model},
                 {"num_params", s.num_params},
                 {"num_active_params", s.num_active_params},
                 {"theta_given", s.theta_given}};
  if (s.rbf.has_value()) {
    const RbfPolicySummary& r = *s.rbf;
    j["policy"]["rbf"] = {{"centres_per_dim", r.centres_per_dim},
                          {"num_centres", r.num_centres},
                          {"lower", VectorToJson(r.lower)},
                          {"upper", VectorToJson(r.upper)},
                          {"width", r.width},
                          {"variance", r.variance},
                          {"bias", r.bias}};
  }
  return j;
}

Json ContinuousResultToJson(const ContinuousResultDocument& d) {
  Json j;
  j["format"] = std::string(kContinuousResultFormat);
  if (!d.job_id.empty()) j["job_id"] = d.job_id;
  j["summary"] = d.summary;
  j["theta"] = VectorToJson(d.theta);
  if (d.value_bandwidth.has_value()) j["value_bandwidth"] = *d.value_bandwidth;
  j["model"] = d.model != nullptr ? RewardModelToJson(*d.model) : Json(nullptr);
  if (d.bootstrap != nullptr) j["bootstrap"] = BootstrapToJson(*d.bootstrap, nullptr, nullptr);
  return j;
}

Json ContinuousResultToJson(const ContinuousCrIrlResult& result) {
  ContinuousResultDocument d;
  d.summary = ContinuousSummaryToJson(result.summary);
  d.theta = result.theta;
  d.value_bandwidth = result.value_bandwidth;
  if (result.model.has_value()) d.model = &*result.model;
  if (result.bootstrap.has_value()) d.bootstrap = &*result.bootstrap;
  return ContinuousResultToJson(d);
}

absl::Status WriteContinuousResultJson(const ContinuousCrIrlResult& result,
                                       const std::string& path) {
  if (!result.model.has_value()) {
    return absl::InvalidArgumentError("model: the result has no reward model to write");
  }
  return WriteJsonFile(ContinuousResultToJson(result), path);
}

}  // namespace crirl::formats
