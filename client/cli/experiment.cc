// `crirl experiment <taxi|lqg|car> [--quick] [--runs N] [--seed S] --out DIR`:
// the thesis chapter-5 experiments (core/experiments/experiments.h). Writes into
// DIR, per figure, <id>.csv (series,x,mean,ci_low,ci_high) and <id>.svg;
// per table, <id>.csv; plus report.md (every table, our numbers next to the
// thesis's, the thesis's claim for each figure, the settings) and
// checks.json (the named scalar outcomes the integration test asserts).
// --quick: few runs/iterations (about a minute each on a 2-core machine).
#include "client/cli/choice_flag.h"
#include "client/cli/command_group.h"
#include "client/cli/exit_codes.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/cli/eval.h"
#include "client/cli/run_cache.h"
#include "core/formats/svg_plot.h"
#include "core/experiments/experiments.h"

namespace crirl::cli {
namespace {

absl::Status WriteFigureCsv(const eval::ExperimentFigure& f, const std::string& path) {
  std::ofstream out(path);
  if (!out) return absl::NotFoundError("cannot create " + path);
  out << "series,x,mean,ci_low,ci_high\n";
  for (const eval::Series& s : f.series) {
    for (size_t i = 0; i < s.x.size(); ++i) {
      out << '"' << s.label << '"' << absl::StrFormat(",%.17g,%.17g,%.17g,%.17g\n", s.x[i],
                                                       s.mean[i], s.lower[i], s.upper[i]);
    }
  }
  out.flush();
  return out ? absl::OkStatus() : absl::InternalError("writing " + path + " failed");
}

absl::Status WriteTableCsv(const eval::ExperimentTable& t, const std::string& path) {
  std::ofstream out(path);
  if (!out) return absl::NotFoundError("cannot create " + path);
  auto row = [&](const std::vector<std::string>& r) {
    for (size_t i = 0; i < r.size(); ++i) out << (i ? "," : "") << '"' << r[i] << '"';
    out << "\n";
  };
  row(t.header);
  for (const auto& r : t.rows) row(r);
  out.flush();
  return out ? absl::OkStatus() : absl::InternalError("writing " + path + " failed");
}

std::string MarkdownTable(const eval::ExperimentTable& t) {
  std::string md = "| " ;
  for (const std::string& h : t.header) md += h + " | ";
  md += "\n|";
  for (size_t i = 0; i < t.header.size(); ++i) md += "---|";
  md += "\n";
  for (const auto& r : t.rows) {
    md += "| ";
    for (const std::string& c : r) md += c + " | ";
    md += "\n";
  }
  return md;
}

absl::Status WriteReport(const eval::ExperimentReport& rep, const std::string& dir,
                         const std::string& command) {
  std::string md = absl::StrCat("# crirl experiment ", rep.name, "\n\nCommand: `", command,
                                "`\n\n");
  for (const std::string& n : rep.notes) md += "- " + n + "\n";
  md += "\nSeeds of the runs: ";
  for (size_t i = 0; i < rep.seeds.size(); ++i) md += (i ? ", " : "") + std::to_string(rep.seeds[i]);
  md += "\n\n## Tables\n\n";
  for (const eval::ExperimentTable& t : rep.tables) {
    md += "### " + t.title + "\n\n" + MarkdownTable(t) + "\n";
    if (absl::Status st = WriteTableCsv(t, dir + "/" + t.id + ".csv"); !st.ok()) return st;
  }
  md += "## Figures\n\n";
  for (const eval::ExperimentFigure& f : rep.figures) {
    std::vector<formats::PlotSeries> ps;
    bool few = false;
    for (const eval::Series& s : f.series) {
      ps.push_back({s.label, s.x, s.mean, s.lower, s.upper, s.dashed});
      few = few || s.x.size() <= 8;
    }
    formats::PlotOptions po;
    po.title = f.title;
    po.x_label = f.x_label;
    po.y_label = f.y_label;
    po.markers = few;
    if (absl::Status st = formats::WriteSvgPlot(ps, po, dir + "/" + f.id + ".svg"); !st.ok()) return st;
    if (absl::Status st = WriteFigureCsv(f, dir + "/" + f.id + ".csv"); !st.ok()) return st;
    md += "### " + f.title + "\n\n![" + f.id + "](" + f.id + ".svg)\n\n";
    md += "Thesis: " + f.thesis_claim + "\n\nOurs (last point, mean [95% CI]):\n\n";
    for (const eval::Series& s : f.series) {
      if (s.mean.empty()) continue;
      md += absl::StrFormat("- %s: %.4g [%.4g, %.4g]\n", s.label, s.mean.back(), s.lower.back(),
                            s.upper.back());
    }
    md += "\n";
  }
  {
    std::ofstream out(dir + "/report.md");
    if (!out) return absl::NotFoundError("cannot create " + dir + "/report.md");
    out << md;
  }
  nlohmann::json checks = nlohmann::json::object();
  for (const auto& [k, v] : rep.checks) {
    checks[k] = std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  }
  nlohmann::json doc = {{"format", "crirl.experiment_checks.v1"}, {"experiment", rep.name},
                        {"seeds", rep.seeds}, {"checks", checks}};
  std::ofstream out(dir + "/checks.json");
  if (!out) return absl::NotFoundError("cannot create " + dir + "/checks.json");
  out << doc.dump(2) << "\n";
  return absl::OkStatus();
}

// --generalize NAME ... (each a Generalization name) replaces *methods
// when given; false, with the error printed, on an unknown name.
bool ReadGeneralize(const std::vector<std::string>& names, std::vector<Generalization>* methods) {
  if (names.empty()) return true;
  methods->clear();
  for (const std::string& g : names) {
    absl::StatusOr<Generalization> parsed = ParseGeneralization(g);
    if (!parsed.ok()) {
      std::cerr << "crirl experiment: error: --generalize: " << parsed.status().message() << "\n";
      return false;
    }
    methods->push_back(*parsed);
  }
  return true;
}

}  // namespace

struct ExperimentState final : CommandGroup {
  std::optional<int> RunParsed() override;

  CLI::App* cmd = nullptr;
  CLI::Option* policy_option = nullptr;
  CLI::Option* absorbing_option = nullptr;
  CLI::Option* knn_option = nullptr;
  CLI::Option* alpha_option = nullptr;
  std::string name, out, adam = "standard", policy = "rbf", knn = "penalised";
  std::vector<std::string> methods, absorbing;
  std::vector<double> eps, sigma2;
  std::vector<std::string> generalize;
  bool quick = false, quiet = false, model_free_only = false, no_sweep = false, resume = false;
  bool no_true_reward = false;
  int runs = 0, iterations = 0, datasets = 0;
  double absorbing_margin = 1.0;
  double alpha = 0.5;
  uint64_t seed = 1;
  int Run();
};

std::unique_ptr<CommandGroup> AddExperimentCommands(CLI::App& app) {
  auto state = std::make_unique<ExperimentState>();
  ExperimentState& s = *state;
  s.cmd = app.add_subcommand("experiment", "Run a thesis chapter-5 experiment");
  s.cmd->add_option("name", s.name,
                    "taxi | lqg | car | lqg-value (the V-estimate study of the continuous "
                    "shaping step) | lqg-generalize (issue 23: --generalize none, q-basis and "
                    "reward-basis with the held-out diagnostic)")
      ->required()
      ->check(CLI::IsMember({"taxi", "lqg", "car", "lqg-value", "lqg-generalize"}));
  s.cmd->add_flag("--quick", s.quick, "few runs / iterations (about a minute)");
  s.cmd->add_option("--runs", s.runs, "override the number of runs (0 = variant default)")
      ->check(CLI::NonNegativeNumber);
  s.cmd->add_option("--iterations", s.iterations,
                    "override the learner iterations (taxi REINFORCE, lqg REINFORCE, car FQI; "
                    "0 = variant default)")
      ->check(CLI::NonNegativeNumber);
  s.cmd->add_option("--datasets", s.datasets,
                    "taxi, lqg-value: independent expert data sets, each with --runs learner "
                    "seeds (0 = variant default: taxi 1, lqg-value 20)")
      ->check(CLI::NonNegativeNumber);
  s.cmd->add_option("--methods", s.methods,
                    "taxi: methods to run, comma-separated display names (default: the "
                    "variant's), e.g. \"true reward,CR-IRL,BC\"")
      ->delimiter(',');
  s.cmd->add_option("--eps", s.eps, "taxi, car: expert eps values, comma-separated (default: the "
                                     "thesis's)")
      ->delimiter(',');
  s.cmd->add_option("--sigma2", s.sigma2,
                    "lqg-value, lqg-generalize: expert variances, comma-separated (default 1,0.01)")
      ->delimiter(',');
  s.cmd->add_option("--generalize", s.generalize,
                    "lqg-generalize: the generalize methods to compare, comma-separated (default "
                    "none,q-basis,reward-basis,scaled-knn,q-basis-scaled,reward-basis-scaled); "
                    "car: CR-IRL's generalize method(s), one solve and curve each (default "
                    "scaled-knn; none = the thesis's extension)")
      ->delimiter(',');
  s.cmd->add_flag("--model-free-only", s.model_free_only,
                  "taxi: skip the model-based ECO-R figures (5.5-5.6)");
  s.cmd->add_flag("--no-sweep", s.no_sweep,
                  "taxi: skip the trajectory-count sweep (Fig. 5.8-5.9)");
  AddChoice(s.cmd, "--adam", s.adam,
            "taxi, lqg: standard (bias-corrected) | no-bias-correction (the thesis "
            "authors' Adam)",
            {"standard", "no-bias-correction"});
  s.policy_option =
      AddChoice(s.cmd, "--policy", s.policy,
                "car: CR-IRL's and BC's policy model: rbf (eq. 5.8, 40 x 40 centres, as "
                "the thesis) | linear (a ~ N(K s, 1))",
                {"rbf", "linear"});
  s.absorbing_option = AddChoices(s.cmd, "--absorbing", s.absorbing,
                                  "car: absorbing-state rule(s) of CR-IRL's reward, "
                                  "comma-separated, one curve each: best (default) | authors | "
                                  "eco-r | none",
                                  {"none", "authors", "best", "eco-r"});
  s.cmd->add_option("--absorbing-margin", s.absorbing_margin,
                    "car: margin of the best rule (r_abs = max + margin x range)")
      ->capture_default_str();
  s.knn_option = AddChoice(s.cmd, "--knn", s.knn,
                           "car: CR-IRL's kNN extension: penalised (5.3.3, 5 neighbours, as the "
                           "thesis authors) | plain (4.3.3, 2 neighbours)",
                           {"penalised", "plain"});
  s.alpha_option =
      s.cmd
          ->add_option("--alpha", s.alpha,
                       "car: weight of the recovered reward in the penalised mix (5.3.3; 1 - "
                       "alpha weighs the density term), 0.5 as the thesis authors")
          ->check(CLI::Range(0.0, 1.0));
  s.cmd->add_flag("--no-true-reward", s.no_true_reward,
                  "car: leave out the true reward's FQI curve (the same for every eps)");
  s.cmd->add_option("--seed", s.seed, "base seed")->capture_default_str();
  s.cmd->add_option("--out", s.out, "output directory")->required();
  s.cmd->add_flag("--resume", s.resume,
                  "taxi, lqg: reuse the learner runs kept under OUT/runs by an earlier "
                  "(interrupted) invocation with the same settings; without it they are "
                  "recomputed (and kept again)");
  s.cmd->add_flag("--quiet", s.quiet, "print nothing on success");
  return state;
}

std::optional<int> ExperimentState::RunParsed() {
  if (!cmd->parsed()) return std::nullopt;
  return Run();
}

int ExperimentState::Run() {
  if (policy_option->count() > 0 && name != "car") {
    return Fail(absl::InvalidArgumentError("--policy applies to the car experiment only"),
                "crirl experiment");
  }
  if ((absorbing_option->count() > 0 || knn_option->count() > 0 ||
       alpha_option->count() > 0) &&
      name != "car") {
    std::cerr << "crirl experiment: error: --absorbing, --knn and --alpha apply to the car "
                 "experiment only\n";
    return 3;
  }
  if (knn == "plain" && alpha_option->count() > 0) {
    std::cerr << "crirl experiment: error: --alpha weighs the penalised mix; --knn plain has "
                 "none\n";
    return 3;
  }
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) {
    return Fail(absl::InvalidArgumentError(
                    absl::StrCat("--out: cannot create ", out, ": ", ec.message())),
                "crirl experiment");
  }
  ProgressCallback progress;
  if (!quiet) {
    progress = [last = -1](const Progress& p) mutable {
      const int pct = static_cast<int>(p.fraction * 100);
      if (pct / 10 > last / 10) {
        std::fprintf(stderr, "  ... %d%%\n", pct);
        last = pct;
      }
      return true;
    };
  }
  // Every learner run of taxi / lqg is kept as it finishes (run_cache.h),
  // so an interrupted full-count run loses at most the unit in progress.
  DirectoryRunCache cache((std::filesystem::path(out) / "runs").string(), resume);
  absl::StatusOr<eval::ExperimentReport> rep;
  if (name == "taxi") {
    eval::TaxiExperimentOptions o = quick ? eval::QuickTaxiExperiment() : eval::TaxiExperimentOptions{};
    if (runs > 0) o.runs = runs;
    if (iterations > 0) o.iterations = iterations;
    if (datasets > 0) o.datasets = datasets;
    o.adam_bias_correction = adam == "standard";
    if (!eps.empty()) o.eps = eps;
    if (model_free_only) o.model_based = false;
    if (no_sweep) o.trajectory_counts.clear();
    if (!methods.empty()) {
      o.methods.clear();
      for (const std::string& m : methods) {
        absl::StatusOr<eval::Method> parsed = eval::ParseMethod(m);
        if (!parsed.ok()) {
          return Fail(absl::InvalidArgumentError(
                          absl::StrCat("--methods: ", parsed.status().message())),
                      "crirl experiment");
        }
        o.methods.push_back(*parsed);
      }
    }
    o.seed = seed;
    o.cache = &cache;
    rep = eval::RunTaxiExperiment(o, progress);
  } else if (name == "lqg") {
    eval::LqgExperimentOptions o = quick ? eval::QuickLqgExperiment() : eval::LqgExperimentOptions{};
    if (runs > 0) o.runs = runs;
    if (iterations > 0) o.iterations = iterations;
    o.adam_bias_correction = adam == "standard";
    o.seed = seed;
    o.cache = &cache;
    rep = eval::RunLqgExperiment(o, progress);
  } else if (name == "lqg-value" || name == "lqg-generalize") {
    eval::LqgValueStudyOptions o =
        quick ? eval::QuickLqgValueStudy() : eval::LqgValueStudyOptions{};
    if (name == "lqg-generalize") {
      o.generalize = {Generalization::kNone,           Generalization::kQBasis,
                      Generalization::kRewardBasis,    Generalization::kScaledExtension,
                      Generalization::kQBasisScaled,   Generalization::kRewardBasisScaled};
      if (!ReadGeneralize(generalize, &o.generalize)) return 3;
      o.landscape_episodes = 0;
    }
    if (!sigma2.empty()) o.sigma2 = sigma2;
    if (runs > 0) o.runs = runs;
    if (datasets > 0) o.datasets = datasets;
    if (iterations > 0) {
      std::erase_if(o.checkpoints, [&](int32_t c) { return c >= iterations; });
      o.checkpoints.push_back(iterations);
    }
    o.adam_bias_correction = adam == "standard";
    o.seed = seed;
    rep = eval::RunLqgValueStudy(o, progress);
  } else {
    eval::CarExperimentOptions o = quick ? eval::QuickCarExperiment() : eval::CarExperimentOptions{};
    if (runs > 0) o.runs = runs;
    if (iterations > 0) o.fqi_iterations = iterations;
    if (!eps.empty()) o.eps = eps;
    o.seed = seed;
    o.policy = policy == "linear" ? ContinuousPolicyModel::kGaussianLinear
                                  : ContinuousPolicyModel::kGaussianRbf;
    if (knn == "plain") o.knn = KnnRewardOptions{};
    if (alpha_option->count() > 0) o.knn.penalty.alpha = alpha;
    o.true_reward = !no_true_reward;
    if (!ReadGeneralize(generalize, &o.generalize)) return 3;
    o.absorbing_margin = absorbing_margin;
    if (!absorbing.empty()) {
      o.absorbing.clear();
      for (const std::string& a : absorbing) o.absorbing.push_back(*ParseAbsorbingRule(a));
    }
    rep = eval::RunCarExperiment(o, progress);
  }
  if (!rep.ok()) {
    std::cerr << "crirl experiment: error: " << rep.status().message() << "\n";
    return ExitCode(rep.status());
  }
  std::string command = absl::StrCat("crirl experiment ", name, quick ? " --quick" : "",
                                     runs > 0 ? absl::StrCat(" --runs ", runs) : "",
                                     iterations > 0 ? absl::StrCat(" --iterations ", iterations)
                                                    : "",
                                     datasets > 0 ? absl::StrCat(" --datasets ", datasets) : "",
                                     methods.empty()
                                         ? ""
                                         : absl::StrCat(" --methods \"",
                                                        absl::StrJoin(methods, ","), "\""),
                                     adam != "standard" ? " --adam " + adam : "",
                                     eps.empty() ? "" : " --eps " + absl::StrJoin(eps, ","),
                                     sigma2.empty() ? "" : " --sigma2 " + absl::StrJoin(sigma2, ","),
                                     generalize.empty()
                                         ? ""
                                         : " --generalize " + absl::StrJoin(generalize, ","),
                                     model_free_only ? " --model-free-only" : "",
                                     absorbing.empty()
                                         ? ""
                                         : " --absorbing " + absl::StrJoin(absorbing, ","),
                                     knn != "penalised" ? " --knn " + knn : "",
                                     alpha_option->count() > 0
                                         ? absl::StrCat(" --alpha ", alpha)
                                         : "",
                                     absorbing_margin != 1.0
                                         ? absl::StrCat(" --absorbing-margin ", absorbing_margin)
                                         : "",
                                     no_sweep ? " --no-sweep" : "",
                                     no_true_reward ? " --no-true-reward" : "",
                                     " --seed ", seed, " --out DIR");
  if (absl::Status st = WriteReport(*rep, out, command); !st.ok()) {
    std::cerr << "crirl experiment: error: " << st.message() << "\n";
    return ExitCode(st);
  }
  if (!quiet) {
    for (const eval::ExperimentTable& t : rep->tables) {
      std::printf("%s\n%s\n", t.title.c_str(), MarkdownTable(t).c_str());
    }
    std::printf("wrote %zu figures (CSV + SVG), %zu tables, report.md, checks.json to %s\n",
                rep->figures.size(), rep->tables.size(), out.c_str());
    if (cache.reused() + cache.stored() > 0) {
      std::printf("learner runs: %lld reused, %lld computed (kept under %s/runs)\n",
                  static_cast<long long>(cache.reused()), static_cast<long long>(cache.stored()),
                  out.c_str());
    }
  }
  return 0;
}

}  // namespace crirl::cli
