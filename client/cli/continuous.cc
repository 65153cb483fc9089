#include "client/cli/continuous.h"

#include "client/cli/choice_flag.h"
#include "client/cli/exit_codes.h"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/formats/continuous_csv.h"
#include "core/formats/csv.h"
#include "core/formats/json_values.h"
#include "core/formats/reward_model_json.h"
#include "core/continuous_crirl.h"
#include "core/envs/car_on_hill.h"
#include "core/envs/lqg.h"
#include "core/status_macros.h"

namespace crirl::cli {
namespace {

using Json = nlohmann::json;

// ---------------------------------------------------------------- arguments

struct SolveFlags {
  // The numeric and on/off flags are bound to these fields, so the help
  // text shows the solver's own defaults.
  ContinuousCrIrlOptions options;
  std::vector<double> sigma;  // empty = 1 for every action component
  bool diagonal_gain = false;
  // The names of options.policy, value_estimator and value_bandwidth_rule.
  std::string policy = std::string(ContinuousPolicyModelName(options.policy));
  std::string value_estimator = std::string(ValueEstimatorName(options.value_estimator));
  std::string value_bandwidth_rule =
      std::string(ValueBandwidthRuleName(options.value_bandwidth_rule));
  std::string generalize = std::string(GeneralizationName(options.generalize.method));
  std::string model;
};

struct EvalArgs {
  std::string model, points, out = "-";
};

struct LqgArgs {
  std::string out, lqg_case = "a";
  int32_t dim = 1, episodes = 20;
  double sigma2 = 1.0;
  uint64_t seed = 1;
};

struct CarArgs {
  std::string out;
  int32_t episodes = 20, grid = 301;
  double eps = 0.1;
  uint64_t seed = 1;
};

// main.cc's `solve` flags that have no meaning on continuous data.
constexpr const char* kFiniteOnlyFlags[] = {
    "--features", "--num-states", "--num-actions", "--eps", "--l2", "--occupancy",
    "--unvisited-penalty", "--absorbing-state", "--table"};

// ---------------------------------------------------------------- helpers

// JSON has no infinity: an unbounded clip is written as null.
Json NumberOrNull(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

absl::Status MakeDirectory(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return absl::NotFoundError("cannot create directory " + dir + ": " + ec.message());
  return absl::OkStatus();
}

// Mean over episodes of the discounted return sum_t gamma^t r_t.
double MeanDiscountedReturn(const ContinuousDataset& data) {
  double total = 0.0;
  for (const ContinuousEpisode& e : data.episodes) {
    double discount = 1.0;
    for (Eigen::Index t = 0; t < e.rewards.size(); ++t) {
      total += discount * e.rewards(t);
      discount *= data.gamma;
    }
  }
  return data.episodes.empty() ? 0.0 : total / static_cast<double>(data.episodes.size());
}

std::string Numbers(const Vector& v) {
  std::vector<std::string> parts;
  for (Eigen::Index i = 0; i < v.size(); ++i) parts.push_back(absl::StrCat(v(i)));
  return absl::StrCat("[", absl::StrJoin(parts, ", "), "]");
}

// ---------------------------------------------------------------- solve

absl::StatusOr<ContinuousCrIrlOptions> BuildOptions(const SolveFlags& f,
                                                    const SolveCommonArgs& common,
                                                    int32_t action_dim) {
  const ContinuousCrIrlOptions defaults;
  ContinuousCrIrlOptions o = f.options;
  if (!f.sigma.empty()) {
    if (f.sigma.size() != 1 && static_cast<int32_t>(f.sigma.size()) != action_dim) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--sigma: ", f.sigma.size(), " values, but the data has action_dim = ", action_dim,
          " (give one value for every component, or one per component)"));
    }
    Vector variance(action_dim);
    for (int32_t i = 0; i < action_dim; ++i) {
      const double sigma = f.sigma[f.sigma.size() == 1 ? 0 : i];
      if (!(sigma > 0.0) || !std::isfinite(sigma)) {
        return absl::InvalidArgumentError(
            absl::StrCat("--sigma: ", sigma, " must be finite and > 0"));
      }
      variance(i) = sigma * sigma;
    }
    o.covariance = variance.asDiagonal();
  }
  o.gain = f.diagonal_gain ? GainStructure::kDiagonal : GainStructure::kFull;
  CRIRL_ASSIGN_OR_RETURN(o.policy, ParseContinuousPolicyModel(f.policy));
  if (o.policy == ContinuousPolicyModel::kGaussianRbf && f.sigma.size() > 1) {
    return absl::InvalidArgumentError(
        "covariance: the RBF policy (eq. 5.8) has a scalar action: give --sigma one value");
  }
  if (o.policy == ContinuousPolicyModel::kGaussianLinear &&
      (o.rbf.centres_per_dim != defaults.rbf.centres_per_dim ||
       o.rbf.width != defaults.rbf.width || o.rbf.bias)) {
    return absl::InvalidArgumentError(
        "--rbf-centres, --rbf-width and --rbf-bias apply to --policy rbf only");
  }
  if (!common.theta.empty()) {
    CRIRL_ASSIGN_OR_RETURN(o.theta, io::ReadTheta(common.theta));
  }
  o.eco_q.relative_tolerance = common.eco_q_tolerance;
  CRIRL_ASSIGN_OR_RETURN(o.eco_r.mode, ParseEcoRMode(common.eco_r));
  o.eco_r.relative_tolerance = common.eco_r_tolerance;
  CRIRL_ASSIGN_OR_RETURN(o.value_estimator, ParseValueEstimator(f.value_estimator));
  CRIRL_ASSIGN_OR_RETURN(o.value_bandwidth_rule, ParseValueBandwidthRule(f.value_bandwidth_rule));
  CRIRL_ASSIGN_OR_RETURN(o.generalize.method, ParseGeneralization(f.generalize));
  CRIRL_ASSIGN_OR_RETURN(o.selection.criterion, ParseCriterion(common.criterion));
  o.selection.definiteness_ratio = common.definiteness_ratio;
  o.selection.sdp.epsilon = common.sdp_epsilon;
  CRIRL_ASSIGN_OR_RETURN(o.solver, ParseSolverPath(common.solver));
  return o;
}

}  // namespace

// Option errors name ContinuousCrIrlOptions fields ("state_bandwidth: ...");
// say which flag sets the field, so the user knows what to change.
absl::Status NameTheFlag(const absl::Status& st) {
  static constexpr std::pair<std::string_view, std::string_view> kFlags[] = {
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
      {"max_samples", "--max-samples"}};
  // Advice inside a message ("loosen eco_q.relative_tolerance") names the
  // flag too; only dotted option paths, which no prose word matches.
  std::string text(st.message().data(), st.message().size());
  const size_t colon = text.find(": ");
  for (const auto& [name, flag] : kFlags) {
    if (name.find('.') == std::string_view::npos) continue;
    const size_t from = colon == std::string::npos ? 0 : colon + 2;
    for (size_t at = text.find(name, from); at != std::string::npos; at = text.find(name, at + flag.size())) {
      text.replace(at, name.size(), flag);
    }
  }
  if (colon != std::string::npos) {
    const std::string field = text.substr(0, colon);
    for (const auto& [name, flag] : kFlags) {
      if (name == field) {
        return absl::Status(st.code(), absl::StrCat(std::string(flag), " (", field, "): ", text.substr(colon + 2)));
      }
    }
  }
  return absl::Status(st.code(), text);
}

namespace {

void PrintSummary(const ContinuousDataset& data, const ContinuousCrIrlOptions& o,
                  const ContinuousCrIrlResult& r) {
  const CrIrlSummary& s = r.summary;
  const KnnRewardOptions& knn = r.model->options();
  const std::string theta =
      r.theta.size() <= 6 ? Numbers(r.theta) : absl::StrCat("(", r.theta.size(), " values)");
  const std::string penalty =
      knn.penalty.enabled
          ? absl::StrCat("penalty alpha ", knn.penalty.alpha, ", k_p = ", knn.penalty.num_neighbors,
                         ", sigma_p ", knn.penalty.bandwidth)
          : std::string("no penalty");
  const std::string policy =
      s.rbf.has_value()
          ? absl::StrCat("Gaussian RBF (eq. 5.8), ", s.rbf->num_centres, " centres (",
                         s.rbf->centres_per_dim, " per dimension) on ", Numbers(s.rbf->lower),
                         " .. ", Numbers(s.rbf->upper), ", width ", s.rbf->width, ", sigma^2 ",
                         s.rbf->variance, s.rbf->bias ? ", bias" : "")
          : absl::StrCat("Gaussian linear, ",
                         o.gain == GainStructure::kDiagonal ? "diagonal" : "full", " gain");
  const std::string selection =
      s.selection.criterion == Criterion::kTraceHeuristic
          ? absl::StrCat("kept ", s.selection.kept, ", flipped ", s.selection.flipped,
                         ", dropped ", s.selection.dropped)
          : absl::StrCat("basis-free projection of the trace functional onto ",
                         s.selection.num_features, " ECO-R dimensions");
  std::printf(
      "crirl solve: continuous data, %d episodes, %lld samples, state_dim %d, action_dim %d, "
      "gamma %.4g\n"
      "  policy: %s, k = %d, theta %s %s\n"
      "  ECO-Q: policy rank %d (bound %d), dimension %d, tolerance %.3g\n"
      "  ECO-R (%s): dimension %d; V estimate over %d neighbours, bandwidth %.4g\n"
      "  selection (%s): %s\n"
      "  reward Hessian: trace %.4g, eigenvalues [%.4g, %.4g]; first-order residual %.3g\n"
      "  model: kNN over %lld support pairs, k = %d, sigma_S %.4g, sigma_A %.4g, %s\n"
      "  time: %.3f s\n",
      s.num_episodes, static_cast<long long>(s.num_steps), data.state_dim, data.action_dim,
      data.gamma, policy.c_str(), s.num_params,
      s.theta_given ? "given" : "fitted (BC)", theta.c_str(), s.eco_q.policy_rank,
      s.eco_q.rank_bound, s.eco_q.dimension, s.eco_q.relative_tolerance,
      std::string(EcoRModeName(s.eco_r.mode)).c_str(), s.eco_r.dimension, o.value_neighbors,
      r.value_bandwidth, std::string(CriterionName(s.selection.criterion)).c_str(),
      selection.c_str(), s.reward_hessian_trace,
      s.reward_hessian_eigenvalues.size() ? s.reward_hessian_eigenvalues.minCoeff() : 0.0,
      s.reward_hessian_eigenvalues.size() ? s.reward_hessian_eigenvalues.maxCoeff() : 0.0,
      s.first_order_residual, static_cast<long long>(r.model->num_support()),
      knn.num_neighbors, knn.state_bandwidth, knn.action_bandwidth, penalty.c_str(),
      s.seconds.count("total") ? s.seconds.at("total") : 0.0);
  if (s.generalization.has_value()) {
    const GeneralizationSummary& g = *s.generalization;
    std::printf("  generalize: %s, basis %d features (width %.4g), first-order rank %d, "
                "dimension %d\n",
                std::string(GeneralizationName(g.method)).c_str(), g.basis_size, g.basis_width,
                g.constraint_rank, g.dimension);
  }
  if (s.holdout.has_value()) {
    const HoldoutDiagnostic& h = *s.holdout;
    std::printf("  held-out (%d folds): gradient %s in-sample %s; Hessian eigenvalues %s "
                "in-sample %s\n  verdict: %s\n",
                h.folds, Numbers(h.heldout_gradient).c_str(),
                Numbers(h.in_sample_gradient).c_str(),
                Numbers(h.heldout_hessian_eigenvalues).c_str(),
                Numbers(h.in_sample_hessian_eigenvalues).c_str(), h.verdict.c_str());
  }
}

}  // namespace

// ---------------------------------------------------------------- commands

struct ContinuousCommands::State {
  CLI::App* solve = nullptr;
  std::vector<CLI::Option*> continuous_only;  // flags added to `solve`
  SolveFlags flags;
  EvalArgs eval;
  LqgArgs lqg;
  CarArgs car;
  CLI::App *eval_cmd = nullptr, *lqg_cmd = nullptr, *car_cmd = nullptr;
  CLI::Option* lqg_case = nullptr;

  int RunSolveContinuous(const SolveCommonArgs& common);
  int RunLqgGenerate();
  int RunCarGenerate();
};

ContinuousCommands::ContinuousCommands(CLI::App& app, CLI::App& solve)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  SolveFlags& f = s.flags;
  s.solve = &solve;
  const std::string group = "Continuous data (header state_0.., action_0..)";
  auto add = [&](CLI::Option* option) {
    option->group(group);
    s.continuous_only.push_back(option);
    return option;
  };
  add(solve.add_option("--sigma", f.sigma,
                       "policy std per action component (one value = all); Sigma = diag(sigma^2)")
          ->delimiter(',')
          ->default_str("1"));
  add(solve.add_flag("--diagonal-gain", f.diagonal_gain, "K = diag(theta) instead of a full gain"));
  add(AddChoice(&solve, "--policy", f.policy,
                "policy model: linear (a ~ N(K s, Sigma)) | rbf (a ~ N(w^T phi(s), "
                "sigma^2), Gaussian RBF features, eq. 5.8, scalar action)",
                {"linear", "rbf"}));
  add(solve.add_option("--rbf-centres", f.options.rbf.centres_per_dim,
                       "--policy rbf: centres per state dimension, on a grid over the data's "
                       "min/max")
          ->capture_default_str());
  add(solve.add_option("--rbf-width", f.options.rbf.width,
                       "--policy rbf: delta of exp(-delta ||s - c||^2) (0 = 1 / (2 h^2), h the "
                       "largest grid spacing)")
          ->capture_default_str());
  add(solve.add_flag("--rbf-bias", f.options.rbf.bias, "--policy rbf: add a constant feature"));
  add(solve.add_option("--bc-ridge", f.options.bc_ridge, "ridge of the closed-form policy fit")
          ->capture_default_str());
  add(solve.add_option("--value-neighbors", f.options.value_neighbors,
                       "neighbours of the V estimate (shaping step)")
          ->capture_default_str());
  add(solve.add_option("--value-bandwidth", f.options.value_bandwidth,
                       "kernel bandwidth of the V estimate (0 = --value-bandwidth-rule)")
          ->capture_default_str());
  add(AddChoice(&solve, "--value-bandwidth-rule", f.value_bandwidth_rule,
                "V estimate bandwidth when --value-bandwidth is 0: adaptive (each "
                "sample's k-th neighbour distance) | median (one h, the median of "
                "those) | scale (Silverman's rule on the states' std)",
                {"adaptive", "median", "scale"}));
  add(AddChoice(&solve, "--value-estimator", f.value_estimator,
                "V estimate of the shaping step: kernel-importance (kernel x "
                "pi(a_i|s_j)/pi(a_i|s_i)) | authors (pi(a_i|s_i) over the neighbours, "
                "row-normalised, the thesis authors' estimator)",
                {"kernel-importance", "authors"}));
  add(AddChoice(&solve, "--generalize", f.generalize,
                "beyond the thesis (docs/algorithm.md): none (Alg. 4.1) | q-basis | "
                "reward-basis (Q or R in a smooth RBF basis) | scaled-knn (the extension's "
                "bandwidths from the data) | q-basis-scaled | reward-basis-scaled",
                {"none", "q-basis", "reward-basis", "scaled-knn", "q-basis-scaled",
                 "reward-basis-scaled"}));
  add(solve.add_option("--basis-size", f.options.generalize.basis_size,
                       "RBF features of --generalize *-basis*")
          ->capture_default_str());
  add(solve.add_option("--holdout-folds", f.options.holdout.folds,
                       "folds of the held-out diagnostic (0 = off)")
          ->capture_default_str());
  add(solve.add_option("--neighbors", f.options.knn.num_neighbors, "kNN extension: neighbours k")
          ->capture_default_str());
  add(solve.add_option("--state-bandwidth", f.options.knn.state_bandwidth, "kNN extension: sigma_S")
          ->capture_default_str());
  add(solve.add_option("--action-bandwidth", f.options.knn.action_bandwidth,
                       "kNN extension: sigma_A")
          ->capture_default_str());
  add(solve.add_flag("--penalize", f.options.knn.penalty.enabled,
                     "soft penalisation of sparse regions (5.3.3)"));
  add(solve.add_option("--alpha", f.options.knn.penalty.alpha,
                       "penalisation: weight of the kNN reward in [0, 1]")
          ->capture_default_str());
  add(solve.add_option("--penalty-neighbors", f.options.knn.penalty.num_neighbors,
                       "penalisation: neighbours k_p")
          ->capture_default_str());
  add(solve.add_option("--penalty-bandwidth", f.options.knn.penalty.bandwidth,
                       "penalisation: sigma_p")
          ->capture_default_str());
  add(solve.add_option("--max-samples", f.options.max_samples,
                       "dense solver: refuse more samples than this (it is O(n^3))")
          ->capture_default_str());
  add(solve.add_option("--model", f.model, "write the reward model JSON here"));

  // `reward` belongs to remote.cc when the remote commands are built in.
  CLI::App* reward = nullptr;
  try {
    reward = app.get_subcommand("reward");
  } catch (const CLI::OptionNotFound&) {
    reward = app.add_subcommand("reward", "Query a recovered reward");
    reward->require_subcommand(1);
  }
  s.eval_cmd = reward->add_subcommand(
      "eval-model", "Evaluate a continuous reward model file at the points of a CSV (local)");
  s.eval_cmd->add_option("--model", s.eval.model,
                         "reward model JSON (solve --model) or continuous result JSON (--out)")
      ->required();
  s.eval_cmd->add_option("--points", s.eval.points, "CSV with columns state_0..,action_0..")
      ->required();
  s.eval_cmd->add_option("--out", s.eval.out, "write state_0..,action_0..,reward CSV (- = stdout)")
      ->capture_default_str();

  CLI::App* lqg = app.add_subcommand("lqg", "Linear-Quadratic Gaussian regulator tools");
  lqg->require_subcommand(1);
  s.lqg_cmd = lqg->add_subcommand("generate", "Write LQG expert trajectories (optimal gain)");
  s.lqg_cmd->add_option("--out", s.lqg.out, "output directory")->required();
  AddChoice(s.lqg_cmd, "--dim", s.lqg.dim, "state and action dimension", {1, 2});
  s.lqg_case = AddChoice(s.lqg_cmd, "--case", s.lqg.lqg_case,
                         "2D only: a = independent, b = coupled dynamics (5.3.5)", {"a", "b"});
  s.lqg_cmd->add_option("--episodes", s.lqg.episodes, "number of episodes (100 steps each)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  s.lqg_cmd->add_option("--sigma2", s.lqg.sigma2, "expert policy variance: Sigma = sigma2 I")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  s.lqg_cmd->add_option("--seed", s.lqg.seed, "sampling seed")->capture_default_str();

  CLI::App* car = app.add_subcommand("car", "Car on the Hill tools");
  car->require_subcommand(1);
  s.car_cmd =
      car->add_subcommand("generate", "Write eps-noisy Car on the Hill expert trajectories");
  s.car_cmd->add_option("--out", s.car.out, "output directory")->required();
  s.car_cmd->add_option("--episodes", s.car.episodes, "number of episodes")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  s.car_cmd->add_option("--eps", s.car.eps, "probability of a uniform random action in [-4, 4]")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  s.car_cmd->add_option("--seed", s.car.seed, "sampling seed")->capture_default_str();
  s.car_cmd->add_option("--grid", s.car.grid,
                        "expert DP grid points per axis (position and velocity)")
      ->capture_default_str()
      ->check(CLI::Range(2, 4001));
}

ContinuousCommands::~ContinuousCommands() = default;

std::optional<int> ContinuousCommands::RunSolve(const SolveCommonArgs& common) {
  State& s = *state_;
  if (common.data == nullptr) return std::nullopt;
  if (formats::IsFinite(*common.data)) {
    for (const CLI::Option* option : s.continuous_only) {
      if (option->count() > 0) {
        return Fail(absl::InvalidArgumentError(absl::StrCat(
            option->get_name(), " applies to continuous trajectories only; ",
            common.trajectories,
            " holds finite data (integer states and actions; continuous data has real ones, "
            "e.g. CSV columns state_0.., action_0..)")));
      }
    }
    return std::nullopt;
  }
  for (const char* name : kFiniteOnlyFlags) {
    const CLI::Option* option = s.solve->get_option_no_throw(name);
    if (option != nullptr && option->count() > 0) {
      return Fail(absl::InvalidArgumentError(
          absl::StrCat(name, " applies to finite trajectories only; ", common.trajectories,
                       " holds continuous trajectories (real-valued states and actions)")));
    }
  }
  return s.RunSolveContinuous(common);
}

int ContinuousCommands::State::RunSolveContinuous(const SolveCommonArgs& common) {
  const ContinuousDataset* data = &std::get<ContinuousDataset>(*common.data);
  absl::StatusOr<ContinuousCrIrlOptions> options =
      BuildOptions(flags, common, data->action_dim);
  if (!options.ok()) return Fail(NameTheFlag(options.status()));
  if (absl::Status st = options->Validate(); !st.ok()) return Fail(NameTheFlag(st));
  absl::StatusOr<ContinuousCrIrlResult> result = SolveContinuous(*data, *options);
  if (!result.ok()) {
    if (result.status().code() == absl::StatusCode::kResourceExhausted) {
      return Fail(absl::ResourceExhaustedError(absl::StrCat(
          result.status().message(),
          options->solver == SolverPath::kDense || options->selection.criterion ==
                                                         Criterion::kTraceHeuristic
              ? "; raise --max-samples, use --solver reduced or fewer episodes"
              : "; use fewer episodes")));
    }
    return Fail(NameTheFlag(result.status()));
  }
  if (!common.out.empty()) {
    if (absl::Status st = io::WriteContinuousResultJson(*result, common.out); !st.ok()) {
      return Fail(st);
    }
  }
  if (!flags.model.empty()) {
    if (absl::Status st = io::WriteRewardModelJson(*result->model, flags.model); !st.ok()) {
      return Fail(st);
    }
  }
  if (!common.quiet) {
    PrintSummary(*data, *options, *result);
    if (!common.out.empty()) std::printf("  wrote %s\n", common.out.c_str());
    if (!flags.model.empty()) std::printf("  wrote %s\n", flags.model.c_str());
  }
  return 0;
}

std::optional<int> ContinuousCommands::Run() {
  State& s = *state_;
  if (s.eval_cmd->parsed()) return RunRewardEvalModel(s.eval.model, s.eval.points, s.eval.out);
  if (s.lqg_cmd->parsed()) return s.RunLqgGenerate();
  if (s.car_cmd->parsed()) return s.RunCarGenerate();
  return std::nullopt;
}

int RunRewardEvalModel(const std::string& model_path, const std::string& points_path,
                       const std::string& out_path) {
  absl::StatusOr<KnnRewardModel> model = io::ReadRewardModelJson(model_path);
  if (!model.ok()) return Fail(model.status());
  io::PointsCsvOptions csv;
  csv.state_dim = model->state_dim();
  csv.action_dim = model->action_dim();
  absl::StatusOr<io::ContinuousPoints> points = io::ReadPoints(points_path, csv);
  if (!points.ok()) return Fail(points.status());
  absl::StatusOr<Vector> rewards = model->Evaluate(points->states, points->actions);
  if (!rewards.ok()) return Fail(rewards.status());
  const absl::Status st =
      out_path == "-"
          ? io::WriteEvaluatedPoints(points->states, points->actions, *rewards, std::cout)
          : io::WriteEvaluatedPoints(points->states, points->actions, *rewards, out_path);
  if (!st.ok()) return Fail(st);
  return 0;
}

int ContinuousCommands::State::RunLqgGenerate() {
  if (lqg_case->count() > 0 && lqg.dim != 2) {
    std::cerr << "crirl: error: --case applies to --dim 2 only (the 1D LQG has one preset)\n";
    return 2;
  }
  const lqg::LqgSpec spec = lqg.dim == 1            ? lqg::Spec1D()
                            : lqg.lqg_case == "a" ? lqg::Spec2DIndependent()
                                                  : lqg::Spec2DCoupled();
  absl::StatusOr<Matrix> gain = lqg::OptimalGain(spec);
  if (!gain.ok()) return Fail(gain.status());
  const Matrix sigma = lqg.sigma2 * Matrix::Identity(spec.action_dim(), spec.action_dim());
  lqg::SamplingOptions so;
  so.num_episodes = lqg.episodes;
  so.seed = lqg.seed;
  absl::StatusOr<ContinuousDataset> data = lqg::SampleEpisodes(spec, *gain, sigma, so);
  if (!data.ok()) return Fail(data.status());
  absl::StatusOr<double> expected = lqg::ExpectedReturn(spec, *gain, sigma);
  if (!expected.ok()) return Fail(expected.status());
  // theta = vec(K), column-major: the layout of solve --theta (full gain).
  const Vector theta = Eigen::Map<const Vector>(gain->data(), gain->size());

  const Json expert = {
      {"format", "crirl.lqg_expert.v1"},
      {"K", io::MatrixToJson(*gain)},
      {"theta", io::VectorToJson(theta)},
      {"sigma2", lqg.sigma2},
      {"expected_return", *expected},
      {"spec",
       {{"preset", lqg.dim == 1 ? "1d" : (lqg.lqg_case == "a" ? "2d-independent" : "2d-coupled")},
        {"A", io::MatrixToJson(spec.A)},
        {"B", io::MatrixToJson(spec.B)},
        {"Q", io::MatrixToJson(spec.Q)},
        {"R", io::MatrixToJson(spec.R)},
        {"noise_std", spec.noise_std},
        {"gamma", spec.gamma},
        {"horizon", spec.horizon},
        {"s0", io::VectorToJson(spec.initial_state())},
        {"action_clip", NumberOrNull(spec.action_clip)},
        {"state_clip", NumberOrNull(spec.state_clip)}}},
      {"sampling", {{"episodes", lqg.episodes}, {"seed", lqg.seed}}}};

  if (absl::Status st = MakeDirectory(lqg.out); !st.ok()) return Fail(st);
  const std::string dir = lqg.out + "/";
  for (const absl::Status& st : {io::WriteContinuousTrajectories(*data, dir + "trajectories.csv"),
                                 io::WriteJsonFile(expert, dir + "expert.json"),
                                 io::WriteTheta(theta, dir + "theta.csv")}) {
    if (!st.ok()) return Fail(st);
  }
  std::printf(
      "crirl lqg generate: %s, %d episodes (%lld steps), sigma2 %.4g, seed %llu -> %s\n"
      "  expert: K* = %s, expected return %.4f (exact, unclipped), sample mean return %.4f\n"
      "  wrote trajectories.csv, expert.json, theta.csv (gamma %.4g)\n",
      lqg.dim == 1 ? "1D" : (lqg.lqg_case == "a" ? "2D case a" : "2D case b"), lqg.episodes,
      static_cast<long long>(data->NumSteps()), lqg.sigma2,
      static_cast<unsigned long long>(lqg.seed), lqg.out.c_str(), Numbers(theta).c_str(),
      *expected, MeanDiscountedReturn(*data), spec.gamma);
  return 0;
}

int ContinuousCommands::State::RunCarGenerate() {
  const car_on_hill::CarOnHillSpec spec;
  car_on_hill::ExpertOptions eo;
  eo.num_positions = car.grid;
  eo.num_velocities = car.grid;
  absl::StatusOr<car_on_hill::DpExpert> expert = car_on_hill::DpExpert::Solve(spec, eo);
  if (!expert.ok()) return Fail(expert.status());
  car_on_hill::SamplingOptions so;
  so.num_episodes = car.episodes;
  so.seed = car.seed;
  absl::StatusOr<ContinuousDataset> data = car_on_hill::SampleEpisodes(*expert, car.eps, so);
  if (!data.ok()) return Fail(data.status());
  int32_t reached_top = 0;
  for (const ContinuousEpisode& e : data->episodes) {
    if (e.terminated && e.rewards.size() > 0 && e.rewards(e.rewards.size() - 1) > 0.0) {
      ++reached_top;
    }
  }

  const Json json = {
      {"format", "crirl.car_on_hill_expert.v1"},
      {"expert", "grid-dp"},
      {"eps", car.eps},
      {"random_action", "uniform"},
      {"grid", {{"num_positions", eo.num_positions}, {"num_velocities", eo.num_velocities}}},
      {"value_iteration", {{"iterations", expert->iterations()}, {"residual", expert->residual()}}},
      {"value_at_s0", expert->Value(spec.initial_state)},
      {"spec",
       {{"mass", spec.mass},
        {"gravity", spec.gravity},
        {"time_step", spec.time_step},
        {"integration_step", spec.integration_step},
        {"gamma", spec.gamma},
        {"horizon", spec.horizon},
        {"initial_state", {spec.initial_state.position, spec.initial_state.velocity}}}},
      {"sampling", {{"episodes", car.episodes}, {"seed", car.seed}}}};

  if (absl::Status st = MakeDirectory(car.out); !st.ok()) return Fail(st);
  const std::string dir = car.out + "/";
  for (const absl::Status& st : {io::WriteContinuousTrajectories(*data, dir + "trajectories.csv"),
                                 io::WriteJsonFile(json, dir + "expert.json")}) {
    if (!st.ok()) return Fail(st);
  }
  std::printf(
      "crirl car generate: %d episodes (%lld steps), eps %.3g, seed %llu, grid %d x %d -> %s\n"
      "  expert: V(s0) = %.4f (%d value iterations); %d of %d episodes reach the top, "
      "mean return %.4f\n"
      "  wrote trajectories.csv, expert.json (gamma %.4g: pass --gamma %.4g to solve)\n",
      car.episodes, static_cast<long long>(data->NumSteps()), car.eps,
      static_cast<unsigned long long>(car.seed), eo.num_positions, eo.num_velocities,
      car.out.c_str(), expert->Value(spec.initial_state), expert->iterations(), reached_top,
      car.episodes, MeanDiscountedReturn(*data), spec.gamma, spec.gamma);
  return 0;
}

}  // namespace crirl::cli
