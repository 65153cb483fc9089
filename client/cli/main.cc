// The `crirl` command line: in-process CR-IRL (`solve`, on finite or, by the
// trajectory header, continuous data: continuous.h), the expert generators
// (`taxi generate`; `lqg generate`, `car generate` of continuous.h), local
// evaluation of a continuous reward model (`reward eval-model`,
// continuous.h) and the remote subcommands of remote.cc
// (`upload`, `submit`, `status`, `watch`, `result`, `list`, `cancel`,
// `reward eval`, `run`) that talk to a crirl_server, the forward-RL reward
// evaluator `eval` (eval.h; also built as `crirl-eval`, this program with
// `eval` implied: CRIRL_IMPLIED_SUBCOMMAND) and the thesis experiments
// `experiment` (experiment.cc). Exit codes: client/cli/exit_codes.h
// (docs/file-formats.md).
//   0 success, 2 usage error, 3 invalid input (bad file, bad value; remote:
//   INVALID_ARGUMENT, NOT_FOUND, OUT_OF_RANGE, ALREADY_EXISTS),
//   4 the data admits no selectable reward, or (remote) the request does not
//   fit the job's state, e.g. the result of an unfinished job
//   (FailedPrecondition), 5 the server is unavailable or the deadline passed
//   (remote: UNAVAILABLE, DEADLINE_EXCEEDED), 1 other (incl. a cancelled job).
#include <malloc.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "absl/strings/str_cat.h"
#include "client/cli/choice_flag.h"
#include "client/cli/command_group.h"
#include "client/cli/continuous.h"
#include "client/cli/eval.h"
#include "client/cli/exit_codes.h"
#include "client/cli/plot.h"
#include "client/cli/trajectory_input.h"
#include "core/crirl.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/finite_mdp.h"
#include "core/formats/csv.h"
#include "core/formats/result_json.h"

namespace {

using crirl::cli::Fail;

struct SolveArgs {
  std::string trajectories, features, theta, out, table;
  int num_states = 0, num_actions = 0, absorbing_state = -1;
  double gamma = 0.99, eps = 0.0, l2 = 1e-4;
  std::string criterion = "tr-proj", eco_r = "model-free", occupancy = "state-times-policy";
  double eco_q_tol = crirl::EcoQOptions{}.relative_tolerance;
  double eco_r_tol = crirl::EcoROptions{}.relative_tolerance;
  double ratio = 0.1;
  std::string solver = "auto";
  double sdp_epsilon = 0.0;
  std::optional<double> penalty;
  bool quiet = false;
  crirl::cli::TrajectoryInputArgs input;
};

int RunSolve(const SolveArgs& a, const crirl::FiniteDataset* dataset) {
  std::optional<crirl::Matrix> features;
  if (!a.features.empty()) {
    auto f = crirl::io::ReadStateFeatures(a.features, a.num_states);
    if (!f.ok()) return Fail(f.status());
    features = std::move(*f);
  }
  crirl::CrIrlOptions o;
  o.eps = a.eps;
  o.bc.l2 = a.l2;
  o.eco_q.relative_tolerance = a.eco_q_tol;
  o.eco_r.relative_tolerance = a.eco_r_tol;
  o.selection.definiteness_ratio = a.ratio;
  o.selection.sdp.epsilon = a.sdp_epsilon;
  auto solver = crirl::ParseSolverPath(a.solver);
  if (!solver.ok()) return Fail(solver.status());
  o.solver = *solver;
  o.completion.absorbing_state = a.absorbing_state;
  o.completion.unvisited_penalty = a.penalty;
  auto crit = crirl::ParseCriterion(a.criterion);
  if (!crit.ok()) return Fail(crit.status());
  o.selection.criterion = *crit;
  auto mode = crirl::ParseEcoRMode(a.eco_r);
  if (!mode.ok()) return Fail(mode.status());
  o.eco_r.mode = *mode;
  auto occ = crirl::ParseOccupancyEstimator(a.occupancy);
  if (!occ.ok()) return Fail(occ.status());
  o.occupancy = *occ;
  if (!a.theta.empty()) {
    auto t = crirl::io::ReadTheta(a.theta);
    if (!t.ok()) return Fail(t.status());
    o.theta = std::move(*t);
  }
  auto result = crirl::SolveFinite(*dataset, features ? &*features : nullptr, o);
  if (!result.ok()) {
    absl::Status st = crirl::cli::NameTheFlag(result.status());
    if (st.code() == absl::StatusCode::kFailedPrecondition && !features && a.theta.empty() &&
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
    if (absl::Status st = crirl::io::WriteResultJson(*result, a.out); !st.ok()) return Fail(st);
  }
  if (!a.table.empty()) {
    if (!result->table.has_value()) {
      return Fail(absl::InvalidArgumentError(
          "--table needs --num-states and --num-actions (the reward table is only defined "
          "when both sizes are known)"));
    }
    if (absl::Status st = crirl::io::WriteRewardTable(*result->table, a.table); !st.ok())
      return Fail(st);
  }
  if (!a.quiet) {
    const crirl::CrIrlSummary& s = result->summary;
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
        s.eco_q.relative_tolerance, std::string(crirl::EcoRModeName(s.eco_r.mode)).c_str(),
        s.eco_r.dimension, std::string(crirl::CriterionName(s.selection.criterion)).c_str(),
        s.selection.criterion == crirl::Criterion::kTraceHeuristic
            ? ("kept " + std::to_string(s.selection.kept) + ", flipped " +
               std::to_string(s.selection.flipped) + ", dropped " +
               std::to_string(s.selection.dropped)).c_str()
            : ("basis-free projection of the trace functional onto " +
               std::to_string(s.selection.num_features) + " ECO-R dimensions").c_str(),
        s.reward_hessian_trace,
        s.reward_hessian_eigenvalues.size() ? s.reward_hessian_eigenvalues.minCoeff() : 0.0,
        s.reward_hessian_eigenvalues.size() ? s.reward_hessian_eigenvalues.maxCoeff() : 0.0,
        s.first_order_residual, s.seconds.at("total"));
    if (!a.out.empty()) std::printf("  wrote %s\n", a.out.c_str());
    if (!a.table.empty()) std::printf("  wrote %s\n", a.table.c_str());
  }
  return 0;
}

struct TaxiArgs {
  int episodes = 100, horizon = crirl::taxi::kHorizon;
  double eps = 0.0, l2 = 1e-4;
  uint64_t seed = 1;
  std::string out, features = "thesis";
};

int RunTaxiGenerate(const TaxiArgs& a) {
  crirl::taxi::ExpertOptions eo;
  eo.eps = a.eps;
  eo.fit.l2 = a.l2;
  auto set = crirl::taxi::ParseFeatureSet(a.features);
  if (!set.ok()) return Fail(set.status());
  auto expert = crirl::taxi::MakeExpert(eo, crirl::taxi::Features(*set));
  if (!expert.ok()) return Fail(expert.status());
  crirl::SamplingOptions so;
  so.num_episodes = a.episodes;
  so.horizon = a.horizon;
  so.seed = a.seed;
  auto data = crirl::SampleEpisodes(expert->mdp, expert->policy, so);
  if (!data.ok()) return Fail(data.status());
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) return Fail(absl::NotFoundError("cannot create directory " + a.out + ": " + ec.message()));
  const std::string dir = a.out + "/";
  for (absl::Status st : {crirl::io::WriteFiniteTrajectories(*data, dir + "trajectories.csv"),
                          crirl::io::WriteStateFeatures(expert->features, dir + "features.csv"),
                          crirl::io::WriteTheta(expert->theta, dir + "theta.csv")}) {
    if (!st.ok()) return Fail(st);
  }
  std::printf(
      "crirl taxi generate: %d episodes (%lld steps), eps %.3g, seed %llu -> %s\n"
      "  expert (%s features): optimal return %.4f, expert return %.4f, fit mean pi(a*|s) "
      "%.4f, min %.4f\n"
      "  wrote trajectories.csv, features.csv (%d x %d), theta.csv (%d values)\n",
      a.episodes, static_cast<long long>(data->NumSteps()), a.eps,
      static_cast<unsigned long long>(a.seed), a.out.c_str(), a.features.c_str(),
      expert->optimal_return, expert->expert_return, expert->fit.mean_taken_probability,
      expert->min_greedy_probability,
      static_cast<int>(expert->features.rows()), static_cast<int>(expert->features.cols()),
      static_cast<int>(expert->theta.size()));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // crirl is a one-shot process: keep freed memory in its heap instead of
  // handing it back to the kernel and faulting it in again. With glibc's
  // defaults, page faults were about a fifth of a whole `crirl solve` (Taxi,
  // 1.81e6 steps: 1.50 -> 1.25 s wall; 1D LQG, 1e6 samples: 4.6 -> 3.4 s,
  // peak RSS 503 -> 575 MiB; docs/benchmarks.md). Results are unchanged. The
  // server keeps the defaults, so its memory goes back after each job.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 256 << 20);
#ifndef CRIRL_VERSION
#define CRIRL_VERSION "unknown"
#endif
  if (argc == 2 && std::string(argv[1]) == "--version") {
    std::printf("%s %s\n", std::filesystem::path(argv[0]).filename().c_str(), CRIRL_VERSION);
    return 0;
  }
#ifdef CRIRL_IMPLIED_SUBCOMMAND
  // crirl-eval: `crirl-eval ARGS` is `crirl eval ARGS`.
  std::vector<char*> implied_argv(argv, argv + argc);
  static char implied[] = CRIRL_IMPLIED_SUBCOMMAND;
  implied_argv.insert(implied_argv.begin() + 1, implied);
  argc = static_cast<int>(implied_argv.size());
  argv = implied_argv.data();
#endif
  CLI::App app{"crirl: Compatible Reward Inverse Reinforcement Learning"};
  app.require_subcommand(1);

  SolveArgs solve;
  CLI::App* s = app.add_subcommand("solve", "Run CR-IRL in-process on a trajectory CSV");
  s->add_option("--trajectories", solve.trajectories,
                crirl::cli::TrajectoriesHelp() + "; finite or continuous data, detected from "
                "the file")->required();
  crirl::cli::AddTrajectoryInput(s, &solve.input);
  s->add_option("--features", solve.features, "state features CSV: state,f0,f1,... (default one-hot)");
  s->add_option("--theta", solve.theta, "expert theta CSV (skips behavioural cloning)");
  s->add_option("--num-states", solve.num_states, "|S| (0 = unknown)")->check(CLI::NonNegativeNumber);
  s->add_option("--num-actions", solve.num_actions, "|A| (0 = unknown)")->check(CLI::NonNegativeNumber);
  s->add_option("--gamma", solve.gamma, "discount factor in (0, 1]")->capture_default_str();
  s->add_option("--eps", solve.eps, "eps of the eps-Boltzmann policy model")->capture_default_str();
  s->add_option("--l2", solve.l2, "L2 penalty of behavioural cloning")->capture_default_str();
  s->add_option("--criterion", solve.criterion, "tr-proj | tr-heu | tr-opt | me-opt")
      ->capture_default_str();
  s->add_option("--solver", solve.solver,
                "auto | reduced | dense (auto: dense for tr-heu, reduced otherwise)")
      ->capture_default_str();
  s->add_option("--sdp-epsilon", solve.sdp_epsilon,
                "tr-opt/me-opt margin: H + eps I <= 0")
      ->capture_default_str();
  s->add_option("--eco-r", solve.eco_r, "model-free | model-based")->capture_default_str();
  s->add_option("--occupancy", solve.occupancy, "state-times-policy (4.9) | monte-carlo (4.8)")
      ->capture_default_str();
  s->add_option("--eco-q-tolerance", solve.eco_q_tol, "relative SVD tolerance for ECO-Q")
      ->capture_default_str();
  s->add_option("--eco-r-tolerance", solve.eco_r_tol, "relative SVD tolerance for ECO-R")
      ->capture_default_str();
  s->add_option("--definiteness-ratio", solve.ratio, "tr-heu filter ratio r")->capture_default_str();
  s->add_option("--unvisited-penalty", solve.penalty,
                "reward of unvisited pairs (default: min over visited)");
  s->add_option("--absorbing-state", solve.absorbing_state,
                "absorbing state id (its reward is translated to 0), -1 for none")
      ->capture_default_str();
  s->add_option("--out", solve.out, "write the JSON result here");
  s->add_option("--table", solve.table, "write the completed reward table CSV here");
  s->add_flag("--quiet", solve.quiet, "print nothing on success");

  TaxiArgs taxi;
  CLI::App* t = app.add_subcommand("taxi", "Taxi domain tools");
  t->require_subcommand(1);
  CLI::App* tg = t->add_subcommand("generate", "Write Taxi expert trajectories, features and theta");
  tg->add_option("--episodes", taxi.episodes, "number of episodes")->capture_default_str()
      ->check(CLI::PositiveNumber);
  tg->add_option("--horizon", taxi.horizon, "maximum steps per episode")->capture_default_str()
      ->check(CLI::PositiveNumber);
  tg->add_option("--eps", taxi.eps, "expert exploration eps in [0, 1)")->capture_default_str()
      ->check(CLI::Range(0.0, 0.999999));
  tg->add_option("--l2", taxi.l2, "L2 penalty of the expert fit")->capture_default_str();
  tg->add_option("--seed", taxi.seed, "sampling seed")->capture_default_str();
  crirl::cli::AddChoice(
      tg, "--features", taxi.features,
      "policy features: thesis (40 per state, 240 parameters) | additive (35, the "
      "old encoding, for comparison)",
      {"thesis", "additive"});
  tg->add_option("--out", taxi.out, "output directory")->required();

  const std::unique_ptr<crirl::cli::CommandGroup> remote = crirl::cli::AddRemoteCommands(app);
  // After `remote`: `reward eval-model` joins its `reward` subcommand.
  crirl::cli::ContinuousCommands continuous(app, *s);
  const std::unique_ptr<crirl::cli::CommandGroup> eval = crirl::cli::AddEvalCommands(app);
  const std::unique_ptr<crirl::cli::CommandGroup> experiment = crirl::cli::AddExperimentCommands(app);
  const std::unique_ptr<crirl::cli::CommandGroup> data = crirl::cli::AddDataCommands(app);  // convert, datasets, jobs
  const std::unique_ptr<crirl::cli::CommandGroup> plot = crirl::cli::AddPlotCommands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  if (s->parsed()) {
    absl::StatusOr<crirl::formats::TrajectoryData> data = crirl::cli::ReadTrajectoryInput(
        solve.trajectories, solve.input, solve.num_states, solve.num_actions, solve.gamma);
    if (!data.ok()) return Fail(data.status());
    const crirl::cli::SolveCommonArgs common{.trajectories = solve.trajectories,
                                             .theta = solve.theta,
                                             .out = solve.out,
                                             .data = &*data,
                                             .gamma = solve.gamma,
                                             .criterion = solve.criterion,
                                             .eco_r = solve.eco_r,
                                             .eco_q_tolerance = solve.eco_q_tol,
                                             .eco_r_tolerance = solve.eco_r_tol,
                                             .definiteness_ratio = solve.ratio,
                                             .solver = solve.solver,
                                             .sdp_epsilon = solve.sdp_epsilon,
                                             .quiet = solve.quiet};
    if (std::optional<int> code = continuous.RunSolve(common)) return *code;
    return RunSolve(solve, &std::get<crirl::FiniteDataset>(*data));
  }
  if (tg->parsed()) return RunTaxiGenerate(taxi);
  if (std::optional<int> code = continuous.Run()) return *code;
  if (std::optional<int> code = remote->RunParsed()) return *code;
  if (std::optional<int> code = eval->RunParsed()) return *code;
  if (std::optional<int> code = experiment->RunParsed()) return *code;
  if (std::optional<int> code = data->RunParsed()) return *code;
  if (std::optional<int> code = plot->RunParsed()) return *code;
  return 2;
}
