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
#include <optional>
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
#include "core/base/status_macros.h"
#include "core/continuous/continuous_crirl.h"
#include "core/envs/car_on_hill.h"
#include "core/envs/lqg.h"
#include "core/formats/continuous_csv.h"
#include "core/formats/csv.h"
#include "core/formats/json_values.h"
#include "core/formats/reward_model_json.h"

namespace crirl::cli {
namespace {

using Json = nlohmann::json;

// ---------------------------------------------------------------- arguments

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

}  // namespace

// ---------------------------------------------------------------- commands

struct ContinuousCommands::State {
  EvalArgs eval;
  LqgArgs lqg;
  CarArgs car;
  CLI::App *eval_cmd = nullptr, *lqg_cmd = nullptr, *car_cmd = nullptr;
  CLI::Option* lqg_case = nullptr;

  int RunLqgGenerate();
  int RunCarGenerate();
};

ContinuousCommands::ContinuousCommands(CLI::App& app) : state_(std::make_unique<State>()) {
  State& s = *state_;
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
  s.eval_cmd->add_option("--points", s.eval.points,
                         "CSV with columns state_0..,action_0.. and optionally done (0 "
                         "continues, 1 enters the absorbing state, 2 another terminal state)")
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

std::optional<int> ContinuousCommands::Run() {
  State& s = *state_;
  if (s.eval_cmd->parsed()) return RunRewardEvalModel(s.eval.model, s.eval.points, s.eval.out);
  if (s.lqg_cmd->parsed()) return s.RunLqgGenerate();
  if (s.car_cmd->parsed()) return s.RunCarGenerate();
  return std::nullopt;
}

int RunRewardEvalModel(const std::string& model_path, const std::string& points_path,
                       const std::string& out_path) {
  absl::StatusOr<formats::RewardModelFile> file = formats::ReadRewardModelFile(model_path);
  if (!file.ok()) return Fail(file.status());
  const KnnRewardModel* model = &file->model;
  formats::PointsCsvOptions csv;
  csv.state_dim = model->state_dim();
  csv.action_dim = model->action_dim();
  absl::StatusOr<formats::ContinuousPoints> points = formats::ReadPoints(points_path, csv);
  if (!points.ok()) return Fail(points.status());
  // A `done` column says how each transition ends (issue 23): the model's
  // terminal rewards apply; without it every point is R(s, a).
  std::vector<TransitionEnd> ends;
  ends.reserve(points->done.size());
  for (uint8_t d : points->done) ends.push_back(static_cast<TransitionEnd>(d));
  absl::StatusOr<Vector> rewards =
      points->done.empty() ? model->Evaluate(points->states, points->actions)
                           : model->EvaluateTransitions(points->states, points->actions, ends);
  if (!rewards.ok()) return Fail(rewards.status());
  // A result document with bootstrap intervals (issue 25) adds the interval
  // of each point as columns, what EvaluateReward answers for the job.
  std::optional<RewardInterval> interval;
  if (file->bootstrap.has_value()) {
    absl::StatusOr<RewardInterval> i = EvaluateRewardInterval(
        *model, *file->bootstrap, points->states, points->actions, ends);
    if (!i.ok()) return Fail(i.status());
    interval = *std::move(i);
  }
  const auto write = [&](auto&& sink) {
    return interval.has_value()
               ? formats::WriteEvaluatedPoints(points->states, points->actions, *rewards,
                                               interval->lower, interval->upper, sink)
               : formats::WriteEvaluatedPoints(points->states, points->actions, *rewards, sink);
  };
  const absl::Status st = out_path == "-" ? write(std::cout) : write(out_path);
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
      {"K", formats::MatrixToJson(*gain)},
      {"theta", formats::VectorToJson(theta)},
      {"sigma2", lqg.sigma2},
      {"expected_return", *expected},
      {"spec",
       {{"preset", lqg.dim == 1 ? "1d" : (lqg.lqg_case == "a" ? "2d-independent" : "2d-coupled")},
        {"A", formats::MatrixToJson(spec.A)},
        {"B", formats::MatrixToJson(spec.B)},
        {"Q", formats::MatrixToJson(spec.Q)},
        {"R", formats::MatrixToJson(spec.R)},
        {"noise_std", spec.noise_std},
        {"gamma", spec.gamma},
        {"horizon", spec.horizon},
        {"s0", formats::VectorToJson(spec.initial_state())},
        {"action_clip", NumberOrNull(spec.action_clip)},
        {"state_clip", NumberOrNull(spec.state_clip)}}},
      {"sampling", {{"episodes", lqg.episodes}, {"seed", lqg.seed}}}};

  if (absl::Status st = MakeDirectory(lqg.out); !st.ok()) return Fail(st);
  const std::string dir = lqg.out + "/";
  for (const absl::Status& st : {formats::WriteContinuousTrajectories(*data, dir + "trajectories.csv"),
                                 formats::WriteJsonFile(expert, dir + "expert.json"),
                                 formats::WriteTheta(theta, dir + "theta.csv")}) {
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
  for (const absl::Status& st : {formats::WriteContinuousTrajectories(*data, dir + "trajectories.csv"),
                                 formats::WriteJsonFile(json, dir + "expert.json")}) {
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
