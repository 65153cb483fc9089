// The `crirl` command line: in-process CR-IRL (`solve`, on finite or, by the
// trajectory header, continuous data: solve.h), the expert generators
// (`taxi generate`; `lqg generate`, `car generate` of continuous.h), local
// evaluation of a continuous reward model (`reward eval-model`,
// continuous.h) and the remote subcommands of remote.cc
// (`upload`, `submit`, `status`, `watch`, `result`, `list`, `cancel`,
// `reward eval`, `run`) that talk to a crirl_server, the forward-RL reward
// evaluator `eval` (eval.h; also built as `crirl-eval`, this program with
// `eval` implied: CRIRL_IMPLIED_SUBCOMMAND) and the thesis experiments
// `experiment` (experiment.cc). Exit codes: the one table of
// client/cli/exit_codes.h (docs/file-formats.md, "Exit codes"); an exception
// that escapes a command is reported there too (FailException), never as an
// abort.
#include <malloc.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "absl/strings/str_cat.h"
#include "client/cli/choice_flag.h"
#include "client/cli/solve.h"
#include "client/cli/continuous.h"
#include "client/cli/command_group.h"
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

// After parse: the exit code of the one subcommand that was parsed.
int RunParsed(crirl::cli::CommandGroup& solve, const TaxiArgs& taxi, const CLI::App* taxi_generate,
              crirl::cli::ContinuousCommands& continuous, crirl::cli::CommandGroup& remote,
              crirl::cli::CommandGroup& eval, crirl::cli::CommandGroup& experiment,
              crirl::cli::CommandGroup& data, crirl::cli::CommandGroup& plot) {
  if (std::optional<int> code = solve.RunParsed()) return *code;
  if (taxi_generate->parsed()) return RunTaxiGenerate(taxi);
  if (std::optional<int> code = continuous.Run()) return *code;
  for (crirl::cli::CommandGroup* group : {&remote, &eval, &experiment, &data, &plot}) {
    if (std::optional<int> code = group->RunParsed()) return *code;
  }
  return crirl::cli::kUsageExitCode;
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

  const std::unique_ptr<crirl::cli::CommandGroup> solve = crirl::cli::AddSolveCommand(app);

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
  crirl::cli::ContinuousCommands continuous(app);
  const std::unique_ptr<crirl::cli::CommandGroup> eval = crirl::cli::AddEvalCommands(app);
  const std::unique_ptr<crirl::cli::CommandGroup> experiment = crirl::cli::AddExperimentCommands(app);
  const std::unique_ptr<crirl::cli::CommandGroup> data = crirl::cli::AddDataCommands(app);  // convert, datasets, jobs
  const std::unique_ptr<crirl::cli::CommandGroup> plot = crirl::cli::AddPlotCommands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : crirl::cli::kUsageExitCode;
  }
  try {
    return RunParsed(*solve, taxi, tg, continuous, *remote, *eval, *experiment, *data, *plot);
  } catch (const std::exception& e) {
    return crirl::cli::FailException(e);
  }
}
