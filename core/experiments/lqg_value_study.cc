// The V-estimate study of experiments.h (RunLqgValueStudy).
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"
#include "core/continuous/continuous_crirl.h"
#include "core/envs/lqg.h"
#include "core/eval/evaluate.h"
#include "core/eval/lqg_policy_gradient.h"
#include "core/experiments/experiment_common.h"
#include "core/experiments/experiments.h"

namespace crirl::eval {
namespace {

struct Variant {
  std::string name;
  ValueEstimator estimator;
  ValueBandwidthRule rule;
  Generalization generalize = Generalization::kNone;
};

std::vector<Variant> Variants() {
  return {{"kernel, median h", ValueEstimator::kKernelImportance,
           ValueBandwidthRule::kMedianNeighbour},
          {"kernel, adaptive h", ValueEstimator::kKernelImportance, ValueBandwidthRule::kAdaptive},
          {"kernel, scale h", ValueEstimator::kKernelImportance, ValueBandwidthRule::kStateScale},
          {"authors", ValueEstimator::kAuthors, ValueBandwidthRule::kAdaptive}};
}

// Quantile q of v by linear interpolation (v non-empty).
double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// J_psi(k) = E[sum_t gamma^t psi(s_t, a_t)] of the 1D Gaussian policy
// N(k s, s2) under `reward`, for each k of `grid`, by Monte Carlo over
// `episodes` episodes of spec.horizon steps with common random numbers (the
// same seed for every k, so differences between grid points are not noise
// of the sampling). Used to tell a reward that is wrong far from the expert
// (its maximiser is away from k*) from one whose learner went astray.
absl::StatusOr<std::vector<double>> ReturnLandscape(const lqg::LqgSpec& spec,
                                                    const BatchReward& reward, double s2,
                                                    const std::vector<double>& grid,
                                                    int32_t episodes, uint64_t seed) {
  std::vector<double> out;
  out.reserve(grid.size());
  lqg::SamplingOptions so;
  so.num_episodes = episodes;
  so.seed = seed;
  for (double k : grid) {
    CRIRL_ASSIGN_OR_RETURN(ContinuousDataset data,
                           lqg::SampleEpisodes(spec, Matrix::Constant(1, 1, k),
                                               Matrix::Constant(1, 1, s2), so));
    CRIRL_ASSIGN_OR_RETURN(Vector r, reward(data.StackedStates(), data.StackedActions()));
    double total = 0.0;
    int64_t row = 0;
    for (const ContinuousEpisode& e : data.episodes) {
      double discount = 1.0;
      for (int64_t t = 0; t < e.num_steps(); ++t, ++row) {
        total += discount * r(row);
        discount *= spec.gamma;
      }
    }
    out.push_back(total / episodes);
  }
  return out;
}

// The mean over runs of |k - k*| at each checkpoint.
std::vector<double> ErrorsAt(const EvaluationResult& r, const std::vector<int32_t>& checkpoints) {
  std::vector<double> out;
  for (int32_t c : checkpoints) out.push_back(internal::MeanAt(r, "gain_error", c));
  return out;
}

}  // namespace

absl::Status LqgValueStudyOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(internal::Positive({{"datasets", datasets},
      {"expert_episodes", expert_episodes}, {"runs", runs}}));
  CRIRL_RETURN_IF_ERROR(internal::AllPositive(sigma2, "sigma2"));
  CRIRL_RETURN_IF_ERROR(internal::AllPositive(checkpoints, "checkpoints"));
  if (landscape_episodes < 0) {
    return absl::InvalidArgumentError("landscape_episodes: must be >= 0");
  }
  if (sigma2.empty()) return absl::InvalidArgumentError("sigma2: empty");
  if (holdout_folds != 0 && holdout_folds < 2) {
    return absl::InvalidArgumentError("holdout_folds: must be 0 (off) or >= 2");
  }
  if (checkpoints.empty() || !std::is_sorted(checkpoints.begin(), checkpoints.end())) {
    return absl::InvalidArgumentError("checkpoints: must be non-empty and increasing");
  }
  return absl::OkStatus();
}

LqgValueStudyOptions QuickLqgValueStudy() { return {.datasets = 5, .checkpoints = {100, 300}}; }

absl::StatusOr<ExperimentReport> RunLqgValueStudy(const LqgValueStudyOptions& options,
                                                  const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  CRIRL_ASSIGN_OR_RETURN(const internal::Lqg1D lqg1d, internal::MakeLqg1D());
  const double kstar = lqg1d.kstar;
  std::vector<Variant> variants = Variants();
  const bool generalization_study = !options.generalize.empty();
  if (generalization_study) {
    variants.clear();
    for (Generalization g : options.generalize) {
      variants.push_back({std::string(GeneralizationName(g)), ValueEstimator::kKernelImportance,
                          ValueBandwidthRule::kMedianNeighbour, g});
    }
  }
  const int32_t iterations = options.checkpoints.back();
  int32_t every = options.checkpoints.front();
  for (int32_t c : options.checkpoints) every = std::gcd(every, c);

  // The landscape grid -1.2, -1.15, ..., 0 (index i = k / 0.05 + 24).
  std::vector<double> grid;
  for (int i = -24; i <= 0; ++i) grid.push_back(0.05 * i);
  auto grid_at = [](double k) { return static_cast<size_t>(std::lround(k / 0.05) + 24); };
  ExperimentTable landscape{"lqg_value_landscape",
                            "1D LQG: each reward's return landscape J_psi(k) (Monte Carlo, "
                            "common random numbers) per data set: its maximiser on the grid, "
                            "its slope at k0 = -0.2, and where REINFORCE ended",
                            {"sigma^2", "data seed", "reward", "argmax k", "slope at k0",
                             "final k", "moved away"},
                            {}};
  ExperimentTable landscape_summary{
      "lqg_value_landscape_summary",
      "1D LQG: return landscapes over data sets (argmax of J_psi(k) on the grid; slope at "
      "k0 = -0.2 from J(-0.25) - J(-0.15))",
      {"sigma^2", "reward", "argmax k median [min, max]", "argmax within 0.1 of k*",
       "slope at k0 towards k*", "moved away", "moved away with the slope at k0 away"},
      {}};

  ExperimentTable generalize_table{
      "lqg_generalize",
      "1D LQG: CR-IRL per generalisation method: fraction of data sets within the true "
      "reward's |k - k*| + 0.05 (same data set and learner seeds), moved away from k*, and the "
      "held-out diagnostic's verdict against the outcome at the last checkpoint",
      {"sigma^2", "reward"},
      {}};
  for (int32_t c : options.checkpoints) {
    generalize_table.header.push_back(absl::StrCat("within true + 0.05, n = ", c));
  }
  for (const char* h : {"moved away from k*", "verdict: optimum at expert",
                        "verdict right (at & within, or not at & not within)",
                        "verdict not at, moved away", "median held-out step",
                        "mean solve s", "failed"}) {
    generalize_table.header.push_back(h);
  }

  ExperimentReport rep;
  rep.name = generalization_study ? "lqg-generalize" : "lqg-value";
  rep.notes.push_back(absl::StrFormat(
      "1D LQG, k* = %.5f, k0 = -0.2 (|k0 - k*| = %.4f); %d data sets per sigma^2 (%d "
      "trajectories, seeds %llu..%llu), %d learner run(s) per reward (the same seeds for the "
      "true reward and every estimator of a data set); REINFORCE + Adam lr 0.002 (%s), 100 "
      "episodes/iteration, learner variance = sigma^2; CR-IRL = tr-proj with the penalised kNN "
      "extension (k = 2, sigma = 4, k_p = 5, alpha = 0.5), V estimate over 10 neighbours.",
      kstar, std::abs(-0.2 - kstar), options.datasets, options.expert_episodes,
      static_cast<unsigned long long>(options.seed),
      static_cast<unsigned long long>(options.seed + options.datasets - 1), options.runs,
      options.adam_bias_correction ? "bias-corrected" : "without bias correction"));
  ExperimentTable table{"lqg_value_study",
                        "1D LQG: |k - k*| after n REINFORCE iterations, per V estimator "
                        "(median [q1, q3], max over data sets)",
                        {"sigma^2", "reward"},
                        {}};
  for (int32_t c : options.checkpoints) {
    table.header.push_back(absl::StrCat("median err n = ", c));
    table.header.push_back(absl::StrCat("max n = ", c));
    table.header.push_back(absl::StrCat("<= true n = ", c));
  }
  table.header.push_back("moved away from k*");
  table.header.push_back("failed");

  const double total = static_cast<double>(options.sigma2.size()) * options.datasets;
  double step = 0.0;
  for (double s2 : options.sigma2) {
    // err[v][d][c]: variant v (0 = true reward), data set d, checkpoint c.
    std::vector<std::vector<std::vector<double>>> err(variants.size() + 1);
    std::vector<int32_t> failed(variants.size() + 1, 0), away(variants.size() + 1, 0);
    std::vector<double> bandwidths(variants.size(), 0.0);
    // Per variant and data set: the landscape's maximiser, whether it rises
    // from k0 towards k* (J(-0.25) > J(-0.15)), the final k, moved away.
    std::vector<std::vector<double>> argmax(variants.size() + 1), final_k(variants.size() + 1);
    std::vector<std::vector<int>> toward(variants.size() + 1), went_away(variants.size() + 1);
    // Generalisation study, per variant and data set: the diagnostic's
    // verdict (1 = at the expert, -1 = no diagnostic), its held-out step,
    // and the solve's seconds.
    std::vector<std::vector<int>> verdict(variants.size() + 1);
    std::vector<std::vector<double>> step_norm(variants.size() + 1), final_away(variants.size() + 1);
    std::vector<double> solve_seconds(variants.size() + 1, 0.0);
    for (int32_t d = 0; d < options.datasets; ++d) {
      CRIRL_ASSIGN_OR_RETURN(ContinuousDataset data,
                             lqg1d.SampleExpert(s2, options.expert_episodes,
                                                options.seed + static_cast<uint64_t>(d)));
      LqgEvaluationOptions e;
      e.runs = options.runs;
      e.record_every = every;
      e.seed = options.seed + static_cast<uint64_t>(d) * 1000;
      e.learner.iterations = iterations;
      e.learner.policy_variance = s2;
      e.learner.adam_bias_correction = options.adam_bias_correction;
      const double lo = step / total, width = 1.0 / total / (variants.size() + 1);
      std::vector<BatchReward> rewards = {LqgTrueReward(lqg1d.spec)};
      std::vector<bool> ok = {true};
      for (size_t v = 0; v < variants.size(); ++v) {
        ContinuousCrIrlOptions co;
        co.covariance = Matrix::Constant(1, 1, s2);
        co.knn.penalty.enabled = true;
        co.value_estimator = variants[v].estimator;
        co.value_bandwidth_rule = variants[v].rule;
        co.generalize.method = variants[v].generalize;
        co.holdout.folds = generalization_study ? options.holdout_folds : 0;
        absl::StatusOr<ContinuousCrIrlResult> cr = SolveContinuous(data, co);
        if (cr.ok()) {
          solve_seconds[v + 1] += cr->summary.seconds.at("total") / options.datasets;
          const bool has = cr->summary.holdout.has_value();
          verdict[v + 1].push_back(has ? (cr->summary.holdout->optimum_at_expert ? 1 : 0) : -1);
          step_norm[v + 1].push_back(has ? cr->summary.holdout->heldout_step_norm : NAN);
        } else {
          verdict[v + 1].push_back(-1);
          step_norm[v + 1].push_back(NAN);
        }
        if (!cr.ok()) {
          rep.notes.push_back(absl::StrFormat("sigma^2 %g, data set %d, %s: CR-IRL failed: %s", s2,
                                              d, variants[v].name,
                                              std::string(cr.status().message())));
          rewards.push_back(nullptr);
          ok.push_back(false);
          continue;
        }
        bandwidths[v] += cr->value_bandwidth / options.datasets;
        rewards.push_back(KnnBatchReward(*cr->model));
        ok.push_back(true);
      }
      for (size_t v = 0; v < rewards.size(); ++v) {
        if (!ok[v]) {
          ++failed[v];
          err[v].push_back(std::vector<double>(options.checkpoints.size(), NAN));
          final_away[v].push_back(NAN);
          continue;
        }
        CRIRL_ASSIGN_OR_RETURN(
            EvaluationResult r,
            EvaluateLqgReward(lqg1d.spec, rewards[v], e,
                              SubProgress(progress, lo + v * width, lo + (v + 1) * width)));
        err[v].push_back(ErrorsAt(r, options.checkpoints));
        const MetricCurves* k = r.Find("k");
        const double last_k = k->summary.mean(k->summary.mean.size() - 1);
        // Moved away: the final k is farther from k* than k0 was.
        const bool moved_away = std::abs(last_k - kstar) > std::abs(-0.2 - kstar);
        if (moved_away) ++away[v];
        final_away[v].push_back(moved_away ? 1.0 : 0.0);
        if (options.landscape_episodes > 0) {
          CRIRL_ASSIGN_OR_RETURN(
              std::vector<double> j,
              ReturnLandscape(lqg1d.spec, rewards[v], s2, grid, options.landscape_episodes,
                              options.seed + static_cast<uint64_t>(d) * 1000 + 999));
          argmax[v].push_back(grid[std::max_element(j.begin(), j.end()) - j.begin()]);
          toward[v].push_back(j[grid_at(-0.25)] > j[grid_at(-0.15)] ? 1 : 0);
          final_k[v].push_back(last_k);
          went_away[v].push_back(moved_away ? 1 : 0);
          landscape.rows.push_back(
              {internal::EpsTag(s2), std::to_string(options.seed + static_cast<uint64_t>(d)),
               v == 0 ? "true reward" : variants[v - 1].name, internal::Fmt(argmax[v].back()),
               toward[v].back() ? "towards k*" : "away from k*", internal::Fmt(last_k),
               moved_away ? "yes" : "no"});
        }
      }
      step += 1.0;
    }
    // Paired comparison with the true reward needs both on the data set; a
    // failed solve counts as "not at least as close".
    for (size_t v = 0; v <= variants.size(); ++v) {
      const std::string name = v == 0 ? "true reward" : variants[v - 1].name;
      std::vector<std::string> row = {internal::EpsTag(s2), name};
      for (size_t c = 0; c < options.checkpoints.size(); ++c) {
        std::vector<double> vals;
        for (const auto& per : err[v]) {
          if (!std::isnan(per[c])) vals.push_back(per[c]);
        }
        if (vals.empty()) {
          row.insert(row.end(), {"-", "-", "-"});
          continue;
        }
        const double med = Quantile(vals, 0.5), q1 = Quantile(vals, 0.25),
                     q3 = Quantile(vals, 0.75), mx = Quantile(vals, 1.0);
        row.push_back(absl::StrFormat("%.3g [%.3g, %.3g]", med, q1, q3));
        row.push_back(internal::Fmt(mx));
        if (v == 0) {
          row.push_back("-");
        } else {
          // At least as close as the true reward on the same data set and
          // learner seeds (a failed solve is not).
          int32_t as_close = 0;
          for (int32_t d = 0; d < options.datasets; ++d) {
            const double mine = err[v][d][c], truth = err[0][d][c];
            if (!std::isnan(mine) && mine <= truth + 1e-12) ++as_close;
          }
          const double frac = static_cast<double>(as_close) / options.datasets;
          row.push_back(absl::StrFormat("%.2f", frac));
          rep.checks.emplace_back(absl::StrFormat("lqg_value.%s.sigma%g.frac_at_least_true_at%d",
                                                  name, s2, options.checkpoints[c]),
                                  frac);
        }
        rep.checks.emplace_back(
            absl::StrFormat("lqg_value.%s.sigma%g.median_err_at%d", name, s2, options.checkpoints[c]),
            med);
        rep.checks.emplace_back(
            absl::StrFormat("lqg_value.%s.sigma%g.max_err_at%d", name, s2, options.checkpoints[c]),
            mx);
      }
      row.push_back(std::to_string(away[v]));
      row.push_back(std::to_string(failed[v]));
      rep.checks.emplace_back(absl::StrFormat("lqg_value.%s.sigma%g.moved_away", name, s2),
                              away[v]);
      table.rows.push_back(std::move(row));
    }
    for (size_t v = 0; generalization_study && v <= variants.size(); ++v) {
      const std::string name = v == 0 ? "true reward" : variants[v - 1].name;
      std::vector<std::string> row = {internal::EpsTag(s2), name};
      const size_t last = options.checkpoints.size() - 1;
      std::vector<int> within_last(options.datasets, 0);
      for (size_t c = 0; c < options.checkpoints.size(); ++c) {
        int32_t within = 0;
        for (int32_t d = 0; d < options.datasets; ++d) {
          const double mine = err[v][d][c], truth = err[0][d][c];
          const bool in = !std::isnan(mine) && mine <= truth + 0.05;
          within += in ? 1 : 0;
          if (c == last) within_last[d] = in ? 1 : 0;
        }
        const double frac = static_cast<double>(within) / options.datasets;
        row.push_back(absl::StrFormat("%.2f", frac));
        rep.checks.emplace_back(absl::StrFormat("lqg_generalize.%s.sigma%g.frac_within_at%d", name,
                                                s2, options.checkpoints[c]),
                                frac);
      }
      row.push_back(std::to_string(away[v]));
      rep.checks.emplace_back(absl::StrFormat("lqg_generalize.%s.sigma%g.moved_away", name, s2),
                              away[v]);
      if (v == 0) {
        row.insert(row.end(), {"-", "-", "-", "-"});
      } else {
        int32_t at = 0, right = 0, judged = 0, not_at_away = 0, away_total = 0;
        std::vector<double> steps;
        for (int32_t d = 0; d < options.datasets; ++d) {
          const int vd = verdict[v][d];
          if (vd < 0) continue;
          ++judged;
          at += vd;
          right += (vd == 1) == (within_last[d] == 1) ? 1 : 0;
          if (final_away[v][d] == 1.0) {
            ++away_total;
            not_at_away += vd == 0 ? 1 : 0;
          }
          if (std::isfinite(step_norm[v][d])) steps.push_back(step_norm[v][d]);
        }
        row.push_back(absl::StrFormat("%d / %d", at, judged));
        row.push_back(absl::StrFormat("%d / %d", right, judged));
        row.push_back(absl::StrFormat("%d / %d", not_at_away, away_total));
        row.push_back(steps.empty() ? "-" : internal::Fmt(Quantile(steps, 0.5)));
        rep.checks.emplace_back(
            absl::StrFormat("lqg_generalize.%s.sigma%g.verdict_right", name, s2),
            judged > 0 ? static_cast<double>(right) / judged : 0.0);
      }
      row.push_back(v == 0 ? "-" : absl::StrFormat("%.3g", solve_seconds[v]));
      row.push_back(std::to_string(failed[v]));
      generalize_table.rows.push_back(std::move(row));
    }
    for (size_t v = 0; options.landscape_episodes > 0 && v <= variants.size(); ++v) {
      const std::string name = v == 0 ? "true reward" : variants[v - 1].name;
      const size_t n = argmax[v].size();
      if (n == 0) continue;
      int32_t near = 0, up = 0, gone = 0, gone_down = 0;
      for (size_t i = 0; i < n; ++i) {
        near += std::abs(argmax[v][i] - kstar) <= 0.1 ? 1 : 0;
        up += toward[v][i];
        gone += went_away[v][i];
        gone_down += went_away[v][i] && !toward[v][i] ? 1 : 0;
      }
      landscape_summary.rows.push_back(
          {internal::EpsTag(s2), name,
           absl::StrFormat("%.3g [%.3g, %.3g]", Quantile(argmax[v], 0.5),
                           Quantile(argmax[v], 0.0), Quantile(argmax[v], 1.0)),
           absl::StrFormat("%d / %zu", near, n), absl::StrFormat("%d / %zu", up, n),
           absl::StrFormat("%d / %zu", gone, n), absl::StrFormat("%d / %d", gone_down, gone)});
      rep.checks.emplace_back(absl::StrFormat("lqg_value.%s.sigma%g.argmax_near_kstar", name, s2),
                              static_cast<double>(near) / n);
      rep.checks.emplace_back(absl::StrFormat("lqg_value.%s.sigma%g.slope_towards", name, s2),
                              static_cast<double>(up) / n);
    }
    for (size_t v = 0; v < variants.size(); ++v) {
      if (variants[v].estimator == ValueEstimator::kAuthors) continue;
      rep.notes.push_back(absl::StrFormat("sigma^2 %g, %s: mean bandwidth %.4g", s2,
                                          variants[v].name, bandwidths[v]));
    }
  }
  if (generalization_study) rep.tables.push_back(std::move(generalize_table));
  rep.tables.push_back(std::move(table));
  if (options.landscape_episodes > 0) {
    rep.tables.push_back(std::move(landscape_summary));
    rep.tables.push_back(std::move(landscape));
  }
  return rep;
}

}  // namespace crirl::eval
