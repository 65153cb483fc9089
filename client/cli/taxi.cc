// The Taxi domain's subcommand of `crirl`:
//
//   taxi generate --out DIR [--episodes N] [--horizon H] [--eps E] [--l2 L]
//                 [--seed S] [--features thesis|additive]
//        samples the eps-Boltzmann Taxi expert (core/envs/taxi_expert.h) and
//        writes DIR/trajectories.csv, DIR/features.csv and DIR/theta.csv
//        (core/formats/csv.h), the inputs of `crirl solve`.
//
// Exit codes: client/cli/exit_codes.h.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "client/cli/choice_flag.h"
#include "client/cli/command_group.h"
#include "client/cli/exit_codes.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/finite_mdp.h"
#include "core/formats/csv.h"

namespace crirl::cli {
namespace {

struct TaxiArgs {
  int episodes = 100, horizon = taxi::kHorizon;
  double eps = 0.0, l2 = 1e-4;
  uint64_t seed = 1;
  std::string out, features = "thesis";
};

int RunTaxiGenerate(const TaxiArgs& a) {
  taxi::ExpertOptions eo;
  eo.eps = a.eps;
  eo.fit.l2 = a.l2;
  auto set = taxi::ParseFeatureSet(a.features);
  if (!set.ok()) return Fail(set.status());
  auto expert = taxi::MakeExpert(eo, taxi::Features(*set));
  if (!expert.ok()) return Fail(expert.status());
  SamplingOptions so;
  so.num_episodes = a.episodes;
  so.horizon = a.horizon;
  so.seed = a.seed;
  auto data = SampleEpisodes(expert->mdp, expert->policy, so);
  if (!data.ok()) return Fail(data.status());
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) return Fail(absl::NotFoundError("cannot create directory " + a.out + ": " + ec.message()));
  const std::string dir = a.out + "/";
  for (absl::Status st : {formats::WriteFiniteTrajectories(*data, dir + "trajectories.csv"),
                          formats::WriteStateFeatures(expert->features, dir + "features.csv"),
                          formats::WriteTheta(expert->theta, dir + "theta.csv")}) {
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

struct TaxiState : CommandGroup {
  TaxiArgs args;
};

}  // namespace

std::unique_ptr<CommandGroup> AddTaxiCommands(CLI::App& app) {
  auto state = std::make_unique<TaxiState>();
  TaxiArgs& a = state->args;
  CLI::App* t = app.add_subcommand("taxi", "Taxi domain tools");
  t->require_subcommand(1);
  CLI::App* tg = state->Runs(
      t->add_subcommand("generate", "Write Taxi expert trajectories, features and theta"),
      [&a] { return RunTaxiGenerate(a); });
  tg->add_option("--episodes", a.episodes, "number of episodes")->capture_default_str()
      ->check(CLI::PositiveNumber);
  tg->add_option("--horizon", a.horizon, "maximum steps per episode")->capture_default_str()
      ->check(CLI::PositiveNumber);
  tg->add_option("--eps", a.eps, "expert exploration eps in [0, 1)")->capture_default_str()
      ->check(CLI::Range(0.0, 0.999999));
  tg->add_option("--l2", a.l2, "L2 penalty of the expert fit")->capture_default_str();
  tg->add_option("--seed", a.seed, "sampling seed")->capture_default_str();
  AddChoice(tg, "--features", a.features,
            "policy features: thesis (40 per state, 240 parameters) | additive (35, the "
            "old encoding, for comparison)",
            {"thesis", "additive"});
  tg->add_option("--out", a.out, "output directory")->required();
  return state;
}

}  // namespace crirl::cli
