#include "client/cli/eval.h"
#include "client/cli/choice_flag.h"
#include "client/cli/plot.h"
#include "client/cli/exit_codes.h"
#include "client/cli/remote_flags.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/formats/csv.h"
#include "core/formats/reward_model_json.h"
#include "client/lib/client.h"
#include "core/envs/car_on_hill.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/eval/lqg_policy_gradient.h"
#include "proto/convert/stored_result.h"

namespace crirl::cli {

absl::Status WriteCurvesCsv(const eval::EvaluationResult& r, const std::string& path) {
  std::ofstream out(path);
  if (!out) return absl::NotFoundError("cannot create " + path);
  out << "iteration";
  for (const eval::MetricCurves& m : r.metrics) {
    out << "," << m.name << "_mean," << m.name << "_ci_low," << m.name << "_ci_high";
  }
  out << "\n";
  for (size_t i = 0; i < r.iterations.size(); ++i) {
    out << r.iterations[i];
    for (const eval::MetricCurves& m : r.metrics) {
      const auto j = static_cast<Eigen::Index>(i);
      out << absl::StrFormat(",%.17g,%.17g,%.17g", m.summary.mean(j), m.summary.lower(j),
                             m.summary.upper(j));
    }
    out << "\n";
  }
  out.flush();
  if (!out) return absl::InternalError("writing " + path + " failed");
  return absl::OkStatus();
}

struct EvalState final : CommandGroup {
  std::optional<int> RunParsed() override;

  CLI::App* cmd = nullptr;
  std::string env, table, model, job, out, learner = "reinforce", features, adam = "standard";
  RemoteFlags remote;  // --job
  bool true_reward = false, quiet = false, no_plot = false;
  int runs = 5, iterations = 0, episodes = 100, eval_every = 10, random_episodes = 1000,
      trees = 50;
  double learning_rate = 0.0, expert_eps = 0.0, sigma2 = 0.01;
  uint64_t seed = 1;

  int Run();
};

namespace {

int EvalFail(const absl::Status& st) { return cli::Fail(st, "crirl eval"); }

int EvalFailRemote(const absl::Status& st, const RemoteFlags& remote) {
  return cli::FailRemote(st, remote, "crirl eval");
}

nlohmann::json Ci(const eval::CurveSummary& s, Eigen::Index i) {
  return {{"mean", s.mean(i)},
          {"ci_low", s.lower(i)},
          {"ci_high", s.upper(i)},
          {"half_width", std::isfinite(s.half_width(i)) ? nlohmann::json(s.half_width(i))
                                                        : nlohmann::json(nullptr)}};
}

}  // namespace

std::unique_ptr<CommandGroup> AddEvalCommands(CLI::App& app) {
  auto state = std::make_unique<EvalState>();
  EvalState& s = *state;
  s.cmd = app.add_subcommand("eval", "Evaluate a reward by forward RL on a built-in environment");
  CLI::App* c = s.cmd;
  c->add_option("--env", s.env, "taxi | lqg (1D, Table 5.1) | car")
      ->required()
      ->check(CLI::IsMember({"taxi", "lqg", "car"}));
  c->add_option("--table", s.table, "reward table CSV (state,a0,a1,...), for taxi");
  c->add_option("--model", s.model, "kNN reward model / continuous result JSON, for lqg and car");
  c->add_option("--job", s.job, "fetch the reward of this finished job from --server");
  AddRemoteFlags(c, &s.remote, "crirl_server address for --job");
  c->add_flag("--true-reward", s.true_reward, "evaluate the environment's own reward");
  c->add_option("--learner", s.learner, "taxi: reinforce | gpomdp | value-iteration; lqg: "
                                        "reinforce | gpomdp; car: FQI always")
      ->capture_default_str();
  c->add_option("--runs", s.runs, "independent runs (seeds seed..seed+runs-1)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--seed", s.seed, "seed of the first run")->capture_default_str();
  c->add_option("--iterations", s.iterations,
                "learner iterations (0 = thesis: taxi 1000, lqg 600, car 20)")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--episodes", s.episodes, "episodes per policy-gradient iteration")
      ->capture_default_str()
      ->check(CLI::Range(2, 1000000));
  c->add_option("--learning-rate", s.learning_rate, "Adam step (0 = thesis: taxi 0.008, lqg 0.002)")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--eval-every", s.eval_every, "record every N iterations")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--expert-eps", s.expert_eps, "taxi: eps of the expert for the KL metric")
      ->capture_default_str();
  c->add_option("--features", s.features,
                "taxi: the learner's state features CSV (state,f0,f1,..., 501 states; "
                "default: the thesis's 40-feature encoding)");
  AddChoice(c, "--adam", s.adam,
            "standard (Kingma & Ba, bias-corrected) | no-bias-correction (the thesis "
            "authors' Adam: first steps about 3.2 x learning rate)",
            {"standard", "no-bias-correction"});
  c->add_option("--sigma2", s.sigma2, "lqg: learner policy variance")->capture_default_str();
  c->add_option("--random-episodes", s.random_episodes, "car: FQI training episodes")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--trees", s.trees, "car: extra-trees per FQI iteration")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--out", s.out, "output directory (curves.csv, curves.svg, summary.json)")->required();
  c->add_flag("--quiet", s.quiet, "print nothing on success");
  c->add_flag("--no-plot", s.no_plot, "do not write curves.svg");
  return state;
}

std::optional<int> EvalState::RunParsed() {
  if (!cmd->parsed()) return std::nullopt;
  return Run();
}

int EvalState::Run() {
  const int given = !table.empty() + !model.empty() + !job.empty() + (true_reward ? 1 : 0);
  if (given != 1) {
    std::cerr << "crirl eval: error: give exactly one of --table, --model, --job, --true-reward\n";
    return 2;
  }
  // The reward under evaluation.
  std::optional<Matrix> reward_table;
  std::optional<KnnRewardModel> reward_model;
  std::string source = "true reward";
  if (!table.empty()) {
    if (env != "taxi") {
      return EvalFail(absl::InvalidArgumentError("--table: a reward table is for --env taxi (use "
                                             "--model for " + env + ")"));
    }
    // 500 rows (Taxi-v3's Discrete(500)) or 501 (crirl's Taxi).
    auto t = formats::ReadStateFeatures(table);
    if (!t.ok()) return EvalFail(absl::InvalidArgumentError("--table: " + std::string(t.status().message())));
    auto full = taxi::FullRewardTable(std::move(*t), "--table");
    if (!full.ok()) return EvalFail(full.status());
    reward_table = std::move(*full);
    source = table;
  } else if (!model.empty()) {
    if (env == "taxi") {
      return EvalFail(absl::InvalidArgumentError(
          "--model: a continuous reward model is for --env lqg or car (use --table for taxi)"));
    }
    auto m = formats::ReadRewardModelJson(model);
    if (!m.ok()) return EvalFail(m.status());
    reward_model = std::move(*m);
    source = model;
  } else if (!job.empty()) {
    auto cl = Connect(remote);
    if (!cl.ok()) return EvalFail(cl.status());
    auto res = (*cl)->GetResult(job);
    if (!res.ok()) return EvalFailRemote(res.status(), remote);
    source = "job " + job + " at " + remote.server;
    if (res->table.size() > 0) {
      if (env != "taxi") {
        return EvalFail(absl::InvalidArgumentError(
            "--job: job " + job + " produced a finite reward table; --env " + env +
            " needs a continuous model"));
      }
      auto full = taxi::FullRewardTable(std::move(res->table), "--job");
      if (!full.ok()) return EvalFail(full.status());
      reward_table = std::move(*full);
    } else if (res->header.has_continuous_model()) {
      if (env == "taxi") {
        return EvalFail(absl::InvalidArgumentError("--job: job " + job +
                                               " produced a continuous model; --env taxi needs a "
                                               "finite reward table"));
      }
      auto m = convert::ToKnnRewardModel(res->header.continuous_model());
      if (!m.ok()) return EvalFail(m.status());
      reward_model = std::move(*m);
    } else {
      return EvalFail(absl::InvalidArgumentError("--job: job " + job +
                                             " has neither a reward table nor a model"));
    }
  }

  if (!features.empty() && env != "taxi") {
    return EvalFail(absl::InvalidArgumentError("--features: learner state features are for --env "
                                           "taxi (lqg and car learners are linear in the state)"));
  }
  eval::EvaluationResult result;
  nlohmann::json settings = {{"env", env}, {"source", source}, {"runs", runs},
                             {"seed", seed}};
  std::vector<ContinuousEpisode> trajectories;
  if (env == "taxi") {
    eval::TaxiEvaluationOptions o;
    auto l = eval::ParseFiniteLearner(learner);
    if (!l.ok()) return EvalFail(absl::InvalidArgumentError("--learner: " + std::string(l.status().message())));
    o.learner = *l;
    o.runs = runs;
    o.seed = seed;
    if (iterations > 0) o.iterations = iterations;
    o.episodes_per_iteration = episodes;
    if (learning_rate > 0) o.learning_rate = learning_rate;
    o.eval_every = eval_every;
    o.expert_eps = expert_eps;
    o.adam_bias_correction = adam == "standard";
    if (!features.empty()) {
      auto f = formats::ReadStateFeatures(features, taxi::kNumStates);
      if (!f.ok()) {
        return EvalFail(absl::InvalidArgumentError("--features: " + std::string(f.status().message())));
      }
      o.learner_features = std::move(*f);
    }
    if (absl::Status st = o.Validate(); !st.ok()) return EvalFail(st);
    if (reward_table && (reward_table->rows() != taxi::kNumStates ||
                         reward_table->cols() != taxi::kNumActions)) {
      return EvalFail(absl::InvalidArgumentError(absl::StrCat(
          table.empty() ? "--job" : "--table", ": reward table is ", reward_table->rows(), " x ",
          reward_table->cols(), ", Taxi needs ", taxi::kNumStates, " x ", taxi::kNumActions)));
    }
    auto r = eval::EvaluateTaxiReward(reward_table ? &*reward_table : nullptr, o);
    if (!r.ok()) return EvalFail(r.status());
    result = std::move(*r);
    settings.update({{"learner", learner}, {"iterations", o.iterations},
                     {"episodes_per_iteration", o.episodes_per_iteration},
                     {"learning_rate", o.learning_rate}, {"eval_every", o.eval_every},
                     {"expert_eps", o.expert_eps}, {"adam", adam},
                     {"features", features.empty() ? std::string("thesis (40)") : features},
                     {"num_features", o.learner_features.size() > 0
                                          ? o.learner_features.cols()
                                          : Eigen::Index{taxi::kNumFeatures}}});
  } else if (env == "lqg") {
    const lqg::LqgSpec spec = lqg::Spec1D();
    eval::LqgEvaluationOptions o;
    if (learner == "gpomdp") {
      o.learner.estimator = eval::GradientEstimator::kGpomdp;
    } else if (learner != "reinforce") {
      return EvalFail(absl::InvalidArgumentError("--learner: lqg takes reinforce or gpomdp, got " +
                                             learner));
    }
    o.runs = runs;
    o.seed = seed;
    if (iterations > 0) o.learner.iterations = iterations;
    o.learner.episodes_per_iteration = episodes;
    if (learning_rate > 0) o.learner.learning_rate = learning_rate;
    o.learner.adam_bias_correction = adam == "standard";
    o.learner.policy_variance = sigma2;
    o.record_every = eval_every;
    if (absl::Status st = o.Validate(); !st.ok()) return EvalFail(st);
    if (reward_model && (reward_model->state_dim() != 1 || reward_model->action_dim() != 1)) {
      return EvalFail(absl::InvalidArgumentError(absl::StrCat(
          model.empty() ? "--job" : "--model", ": model is over ", reward_model->state_dim(),
          "D states and ", reward_model->action_dim(), "D actions; --env lqg is the 1D LQG")));
    }
    auto r = eval::EvaluateLqgReward(
        spec, reward_model ? eval::KnnBatchReward(*reward_model) : eval::LqgTrueReward(spec), o);
    if (!r.ok()) return EvalFail(r.status());
    result = std::move(*r);
    settings.update({{"learner", learner}, {"iterations", o.learner.iterations},
                     {"episodes_per_iteration", o.learner.episodes_per_iteration},
                     {"learning_rate", o.learner.learning_rate}, {"sigma2", sigma2},
                     {"adam", adam},
                     {"record_every", o.record_every}});
  } else {
    const car_on_hill::CarOnHillSpec spec;
    eval::CarEvaluationOptions o;
    o.runs = runs;
    o.seed = seed;
    o.fqi.num_random_episodes = random_episodes;
    o.fqi.fqi.trees.num_trees = trees;
    if (iterations > 0) o.fqi.fqi.iterations = iterations;
    if (absl::Status st = o.Validate(); !st.ok()) return EvalFail(st);
    if (reward_model && (reward_model->state_dim() != 2 || reward_model->action_dim() != 1)) {
      return EvalFail(absl::InvalidArgumentError(absl::StrCat(
          model.empty() ? "--job" : "--model", ": model is over ", reward_model->state_dim(),
          "D states and ", reward_model->action_dim(),
          "D actions; --env car needs (p, v) states and 1D actions")));
    }
    auto r = eval::EvaluateCarReward(spec,
                                     reward_model ? eval::KnnTransitionReward(*reward_model)
                                                  : car_on_hill::TrueRewardFunction(),
                                     o);
    if (!r.ok()) return EvalFail(r.status());
    result = std::move(r->curves);
    trajectories = std::move(r->trajectories);
    settings.update({{"learner", "fqi"}, {"iterations", o.fqi.fqi.iterations},
                     {"random_episodes", random_episodes}, {"trees", trees}});
  }

  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) return EvalFail(absl::NotFoundError("--out: cannot create directory " + out + ": " + ec.message()));
  if (absl::Status st = WriteCurvesCsv(result, out + "/curves.csv"); !st.ok()) return EvalFail(st);
  if (!no_plot) {
    // The learning curve of the return, drawn from the CSV just written
    // (the same code as `crirl plot curves`).
    // With the environment's references of the return (the expert's ...).
    if (absl::Status st = PlotCurvesCsv(out + "/curves.csv", "return",
                                        absl::StrCat(env, ": return of the policy learned on the reward (mean, 95% interval)"),
                                        out + "/curves.svg", ReferencesFor(result.reference, {"return"}));
        !st.ok()) {
      return EvalFail(st);
    }
  }
  nlohmann::json summary;
  summary["format"] = "crirl.eval_summary.v1";
  summary["settings"] = settings;
  summary["seeds"] = result.seeds;
  summary["iterations"] = result.iterations;
  for (const auto& [name, value] : result.reference) summary["reference"][name] = value;
  for (const eval::MetricCurves& m : result.metrics) {
    const Eigen::Index last = m.summary.mean.size() - 1;
    summary["metrics"][m.name] = {{"initial", Ci(m.summary, 0)}, {"final", Ci(m.summary, last)},
                                  {"num_runs", m.summary.num_runs}};
  }
  if (!result.speed.empty()) {
    nlohmann::json sp = nlohmann::json::array();
    for (const eval::LearningSpeed& s : result.speed) {
      sp.push_back({{"iteration", s.iteration ? nlohmann::json(*s.iteration) : nlohmann::json(nullptr)},
                    {"final_normalised", s.final_normalised}});
    }
    summary["learning_speed"] = {{"fraction", 0.9}, {"runs", sp}};
  }
  if (!trajectories.empty()) {
    const ContinuousEpisode& e = trajectories[0];
    const bool goal = e.rewards.size() > 0 && e.rewards(e.rewards.size() - 1) > 0;
    summary["greedy_trajectory"] = {{"steps", e.num_steps()}, {"reached_goal", goal}};
  }
  {
    std::ofstream js(out + "/summary.json");
    if (!js) return EvalFail(absl::NotFoundError("cannot create " + out + "/summary.json"));
    js << summary.dump(2) << "\n";
  }
  if (!quiet) {
    std::printf("crirl eval: %s on %s, %zu run(s), seeds %llu..%llu\n", source.c_str(),
                env.c_str(), result.seeds.size(), static_cast<unsigned long long>(result.seeds.front()),
                static_cast<unsigned long long>(result.seeds.back()));
    for (const auto& [name, value] : result.reference) std::printf("  %s = %.6g\n", name.c_str(), value);
    std::printf("  %-14s %22s %22s\n", "metric", "first (95% CI)", "final (95% CI)");
    for (const eval::MetricCurves& m : result.metrics) {
      const Eigen::Index last = m.summary.mean.size() - 1;
      std::printf("  %-14s %10.5g [%.4g, %.4g] %10.5g [%.4g, %.4g]\n", m.name.c_str(),
                  m.summary.mean(0), m.summary.lower(0), m.summary.upper(0), m.summary.mean(last),
                  m.summary.lower(last), m.summary.upper(last));
    }
    std::printf("  wrote %s/curves.csv,%s %s/summary.json\n", out.c_str(),
                no_plot ? "" : absl::StrCat(" ", out, "/curves.svg,").c_str(), out.c_str());
  }
  return 0;
}

}  // namespace crirl::cli
