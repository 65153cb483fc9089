#include "client/cli/solve.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <variant>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/cli/exit_codes.h"
#include "client/cli/spec_flags.h"
#include "client/cli/trajectory_input.h"
#include "core/base/thread_executor.h"
#include "core/continuous/continuous_crirl.h"
#include "core/crirl.h"
#include "core/formats/csv.h"
#include "core/formats/dataset_reader.h"
#include "core/formats/result_json.h"
#include "core/formats/reward_model_json.h"
#include "proto/convert/dataset.h"
#include "proto/convert/job_spec.h"

namespace crirl::cli {
namespace {

void PrintBootstrap(const std::optional<BootstrapIntervals>& b, const char* points);

struct SolveArgs {
  std::string trajectories, features, out, table, model;
  int num_states = 0, num_actions = 0, absorbing_state = -1;
  double gamma = 0.0;  // 0: the file's, else 0.99 (AddGammaFlag)
  const CLI::Option* gamma_flag = nullptr;
  bool quiet = false;
  // --bootstrap's replicates on this many threads (0 = the machine's cores);
  // the intervals are the same bit for bit whatever the count.
  int bootstrap_threads = 0;
  TrajectoryInputArgs input;
  SpecFlags spec;
  // The data flags of one domain (the spec flags keep their own lists).
  std::vector<const CLI::Option*> finite_only, continuous_only;
};

std::string Numbers(const Vector& v) {
  std::vector<std::string> parts;
  for (Eigen::Index i = 0; i < v.size(); ++i) parts.push_back(absl::StrCat(v(i)));
  return absl::StrCat("[", absl::StrJoin(parts, ", "), "]");
}

// The executor of --bootstrap-threads (0: one thread per core).
TaskExecutor BootstrapExecutor(int threads) {
  if (threads == 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return ThreadExecutor(threads);
}

int RunFinite(const SolveArgs& a, const FiniteDataset& dataset, CrIrlOptions o,
              const Matrix* features) {
  o.bootstrap.executor = BootstrapExecutor(a.bootstrap_threads);
  auto result = SolveFinite(dataset, features, o);
  if (!result.ok()) {
    absl::Status st = NameTheFlag(result.status());
    if (st.code() == absl::StatusCode::kFailedPrecondition && features == nullptr &&
        a.spec.theta.empty() &&
        st.message().find("ECO-R space is empty") != absl::string_view::npos) {
      // One-hot features give every visited pair its own policy parameter,
      // so the model-free ECO-R vanish on D (docs/algorithm.md).
      st = absl::FailedPreconditionError(absl::StrCat(
          st.message(), "; with one-hot (tabular) features pass --features (e.g. the "
          "features.csv of `crirl taxi generate`), --eco-r model-based, or a larger "
          "--eco-q-tolerance"));
    }
    return Fail(st);
  }
  if (!a.out.empty()) {
    if (absl::Status st = formats::WriteResultJson(*result, a.out); !st.ok()) return Fail(st);
  }
  if (!a.table.empty()) {
    if (!result->table.has_value()) {
      return Fail(absl::InvalidArgumentError(
          "--table needs --num-states and --num-actions (the reward table is only defined "
          "when both sizes are known)"));
    }
    if (absl::Status st = formats::WriteRewardTable(*result->table, a.table); !st.ok())
      return Fail(st);
  }
  if (!a.quiet) {
    const CrIrlSummary& s = result->summary;
    std::printf(
        "crirl solve: %d episodes, %lld steps, |D| = %d pairs over %d states\n"
        "  policy: eps-Boltzmann, k = %d (%d active), %s\n"
        "  ECO-Q: policy rank %d (bound %d), dimension %d, tolerance %.3g\n"
        "  ECO-R (%s): dimension %d\n"
        "  selection (%s): %s\n"
        "  reward Hessian: trace %.4g, eigenvalues [%.4g, %.4g]; first-order residual %.3g\n"
        "  time: %.3f s\n",
        s.num_episodes, static_cast<long long>(s.num_steps), s.num_pairs,
        s.num_visited_states, s.num_params, s.num_active_params,
        s.theta_given ? "theta given"
                      : ("BC mean pi(a|s) " + std::to_string(s.bc->mean_taken_probability)).c_str(),
        s.eco_q.policy_rank, s.eco_q.rank_bound, s.eco_q.dimension,
        s.eco_q.relative_tolerance, std::string(EcoRModeName(s.eco_r.mode)).c_str(),
        s.eco_r.dimension, std::string(CriterionName(s.selection.criterion)).c_str(),
        s.selection.criterion == Criterion::kTraceHeuristic
            ? ("kept " + std::to_string(s.selection.kept) + ", flipped " +
               std::to_string(s.selection.flipped) + ", dropped " +
               std::to_string(s.selection.dropped)).c_str()
            : ("basis-free projection of the trace functional onto " +
               std::to_string(s.selection.num_features) + " ECO-R dimensions").c_str(),
        s.reward_hessian_trace,
        s.reward_hessian_eigenvalues.size() ? s.reward_hessian_eigenvalues.minCoeff() : 0.0,
        s.reward_hessian_eigenvalues.size() ? s.reward_hessian_eigenvalues.maxCoeff() : 0.0,
        s.first_order_residual, s.seconds.at("total"));
    PrintBootstrap(result->bootstrap, "visited pairs");
    if (!a.out.empty()) std::printf("  wrote %s\n", a.out.c_str());
    if (!a.table.empty()) std::printf("  wrote %s\n", a.table.c_str());
  }
  return 0;
}

// One line on the bootstrap intervals (issue 25), when the solve ran one.
void PrintBootstrap(const std::optional<BootstrapIntervals>& b, const char* points) {
  if (!b.has_value()) return;
  std::vector<double> widths;
  for (Eigen::Index i = 0; i < b->lower.size(); ++i) {
    if (std::isfinite(b->lower(i))) widths.push_back(b->upper(i) - b->lower(i));
  }
  std::printf("  bootstrap: %d replicates (%d without a reward), level %.3g: %.1f%% of the %s "
              "have a stable sign, median interval width %.3g\n",
              b->replicates, b->failed_replicates, b->level, 100.0 * b->stable_sign_fraction,
              points, widths.empty() ? 0.0 : Quantile(widths, 0.5));
}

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
  std::string terminal;
  if (const auto& t = r.model->terminal(); t.has_value()) {
    terminal = absl::StrCat(
        "; absorbing state (", std::string(AbsorbingRuleName(o.absorbing.rule)),
        "): continuing R + ", t->continuing_offset, ", entering it ",
        t->absorbing_replaces_pair_reward ? "" : "R + offset + ", t->absorbing_constant,
        t->other_terminal_constant.has_value()
            ? absl::StrCat(", other terminal R + offset + ", *t->other_terminal_constant)
            : std::string(", other terminal R + offset"));
  }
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
      knn.num_neighbors, knn.state_bandwidth, knn.action_bandwidth, (penalty + terminal).c_str(),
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

int RunContinuous(const SolveArgs& a, const ContinuousDataset& data,
                  ContinuousCrIrlOptions o) {
  o.bootstrap.executor = BootstrapExecutor(a.bootstrap_threads);
  absl::StatusOr<ContinuousCrIrlResult> result = SolveContinuous(data, o);
  if (!result.ok()) {
    if (result.status().code() == absl::StatusCode::kResourceExhausted) {
      return Fail(absl::ResourceExhaustedError(absl::StrCat(
          result.status().message(),
          o.solver == SolverPath::kDense || o.selection.criterion == Criterion::kTraceHeuristic
              ? "; raise --max-samples, use --solver reduced or fewer episodes"
              : "; use fewer episodes")));
    }
    return Fail(NameTheFlag(result.status()));
  }
  if (!a.out.empty()) {
    if (absl::Status st = formats::WriteContinuousResultJson(*result, a.out); !st.ok()) {
      return Fail(st);
    }
  }
  if (!a.model.empty()) {
    if (absl::Status st = formats::WriteRewardModelJson(*result->model, a.model); !st.ok()) {
      return Fail(st);
    }
  }
  if (!a.quiet) {
    PrintSummary(data, o, *result);
    PrintBootstrap(result->bootstrap, "samples");
    if (!a.out.empty()) std::printf("  wrote %s\n", a.out.c_str());
    if (!a.model.empty()) std::printf("  wrote %s\n", a.model.c_str());
  }
  return 0;
}

// The first flag given among `options`, or "".
std::string GivenFlag(const std::vector<const CLI::Option*>& options) {
  for (const CLI::Option* option : options) {
    if (option->count() > 0) return option->get_name();
  }
  return "";
}

int RunSolve(const SolveArgs& a) {
  if (absl::Status st = CheckGammaFlag(a.gamma_flag, a.gamma); !st.ok()) return Fail(st);
  absl::StatusOr<formats::TrajectoryData> data = ReadTrajectoryInput(
      a.trajectories, a.input, a.num_states, a.num_actions, a.gamma, a.absorbing_state);
  if (!data.ok()) return Fail(data.status());
  const bool continuous = !formats::IsFinite(*data);
  std::string other = GivenFlag(continuous ? a.finite_only : a.continuous_only);
  if (other.empty()) other = OtherDomainFlag(a.spec, continuous);
  if (!other.empty()) {
    return Fail(absl::InvalidArgumentError(
        continuous ? absl::StrCat(other, " applies to finite trajectories only; ", a.trajectories,
                                  " holds continuous trajectories (real-valued states and "
                                  "actions)")
                   : absl::StrCat(other, " applies to continuous trajectories only; ",
                                  a.trajectories,
                                  " holds finite data (integer states and actions; continuous "
                                  "data has real ones, e.g. CSV columns state_0.., action_0..)")));
  }
  if (continuous) {
    const ContinuousDataset& dataset = std::get<ContinuousDataset>(*data);
    absl::StatusOr<v1::DatasetHeader> header = convert::ToContinuousHeader(dataset, {});
    if (!header.ok()) return Fail(header.status());
    absl::StatusOr<convert::JobOptions> o = ResolveSpecFlags(a.spec, *header);
    if (!o.ok()) return Fail(o.status());
    return RunContinuous(a, dataset, std::get<ContinuousCrIrlOptions>(*o));
  }
  const FiniteDataset& dataset = std::get<FiniteDataset>(*data);
  std::optional<Matrix> features;
  if (!a.features.empty()) {
    absl::StatusOr<Matrix> f = formats::ReadStateFeatures(a.features, a.num_states);
    if (!f.ok()) return Fail(f.status());
    features = std::move(*f);
  }
  convert::UploadHeaderOptions h;
  h.features = features ? &*features : nullptr;
  if (a.absorbing_state >= 0) h.absorbing_state = a.absorbing_state;
  const v1::DatasetHeader header = convert::ToFiniteHeader(dataset, h);
  absl::StatusOr<convert::JobOptions> o = ResolveSpecFlags(a.spec, header);
  if (!o.ok()) return Fail(o.status());
  return RunFinite(a, dataset, std::get<CrIrlOptions>(*o), features ? &*features : nullptr);
}

struct SolveCommand final : CommandGroup {
  SolveArgs args;
};

}  // namespace

std::unique_ptr<CommandGroup> AddSolveCommand(CLI::App& app) {
  auto group = std::make_unique<SolveCommand>();
  SolveArgs& a = group->args;
  CLI::App* s = group->Runs(app.add_subcommand("solve", "Run CR-IRL in-process on a trajectory CSV"),
                            [&a] { return RunSolve(a); });
  s->add_option("--trajectories", a.trajectories,
                TrajectoriesHelp() + "; finite or continuous data, detected from the file")
      ->required();
  AddTrajectoryInput(s, &a.input);
  CLI::Option* features = s->add_option("--features", a.features,
                                         "state features CSV: state,f0,f1,... (default one-hot)");
  CLI::Option* num_states =
      s->add_option("--num-states", a.num_states, "|S| (0 = unknown)")->check(CLI::NonNegativeNumber);
  CLI::Option* num_actions = s->add_option("--num-actions", a.num_actions, "|A| (0 = unknown)")
                                 ->check(CLI::NonNegativeNumber);
  a.gamma_flag = AddGammaFlag(s, &a.gamma);
  AddSpecFlags(s, &a.spec);
  CLI::Option* absorbing =
      s->add_option("--absorbing-state", a.absorbing_state,
                    "absorbing state id (its reward is translated to 0), -1 for none")
          ->capture_default_str();
  s->add_option("--out", a.out, "write the JSON result here");
  CLI::Option* table = s->add_option("--table", a.table, "write the completed reward table CSV here");
  a.finite_only = {features, num_states, num_actions, absorbing, table};
  s->add_flag("--quiet", a.quiet, "print nothing on success");
  s->add_option("--bootstrap-threads", a.bootstrap_threads,
                "--bootstrap: run the replicates on this many threads (0 = one per core); "
                "the intervals do not depend on it")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  a.continuous_only = {s->add_option("--model", a.model, "write the reward model JSON here")
                           ->group("Continuous data (header state_0.., action_0..)")};
  return group;
}

}  // namespace crirl::cli
