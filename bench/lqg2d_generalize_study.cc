// The 2D LQG half of issue 23's study (item 4): does the default continuous
// CR-IRL reward (generalize = scaled-knn, 2-fold held-out diagnostic) teach
// REINFORCE on the 2D LQG of thesis 5.3.5 as well as the true reward, and
// does the held-out verdict predict it? Not a benchmark and not a test: a
// study program whose output docs/results.md quotes ("2D LQG").
//
// Per case, sigma^2 and data set d (seed + d): 20 expert trajectories of
// the optimal gain K* with Sigma = sigma^2 I; CR-IRL (tr-proj, penalised kNN
// extension, the library's defaults otherwise) per method; REINFORCE from
// K0 = -0.2 I (thesis 5.3.1 settings: Adam lr 0.002, 100 episodes per
// iteration, learner variance = sigma^2) on each reward and on the true one,
// with the same learner seed (seed + 1000 d). Case a (independent dynamics)
// learns diag(K) as the thesis's 2D policy class; case b (coupled) has a
// non-diagonal K* and learns the full gain.
//   Outcome per reward: ||K - K*||_F at each checkpoint; "within" = at most
//   the true reward's + 0.05 on the same data set and learner seed; "moved
//   away" = the final ||K - K*||_F above ||K0 - K*||_F.
// Usage:
//   nice -n 10 build/bench/lqg2d_generalize_study --case a --sigma2 1,0.01
//     --datasets 20 --seed 1000 --checkpoints 100,600 [--methods scaled-knn,none]
//     [--csv out.csv]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "core/continuous/continuous_crirl.h"
#include "core/envs/lqg.h"
#include "core/eval/evaluate.h"
#include "core/eval/lqg_policy_gradient.h"
#include "core/steps/generalization.h"

namespace crirl {
namespace {

struct Args {
  std::string lqg_case = "a";
  std::vector<double> sigma2 = {1.0, 0.01};
  int32_t datasets = 20;
  uint64_t seed = 1000;
  std::vector<int32_t> checkpoints = {100, 600};
  std::vector<Generalization> methods = {Generalization::kScaledExtension};
  std::string csv;
};

[[noreturn]] void Usage(const std::string& why) {
  std::fprintf(stderr, "lqg2d_generalize_study: %s\n", why.c_str());
  std::exit(2);
}

Args Parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) Usage(flag + " needs a value");
    const std::string value = argv[++i];
    if (flag == "--case") {
      if (value != "a" && value != "b") Usage("--case: a or b");
      a.lqg_case = value;
    } else if (flag == "--sigma2") {
      a.sigma2.clear();
      for (absl::string_view p : absl::StrSplit(value, ',')) {
        double v = 0;
        if (!absl::SimpleAtod(p, &v) || !(v > 0)) Usage("--sigma2: positive numbers");
        a.sigma2.push_back(v);
      }
    } else if (flag == "--datasets") {
      if (!absl::SimpleAtoi(value, &a.datasets) || a.datasets < 1) Usage("--datasets: >= 1");
    } else if (flag == "--seed") {
      if (!absl::SimpleAtoi(value, &a.seed)) Usage("--seed: an integer");
    } else if (flag == "--checkpoints") {
      a.checkpoints.clear();
      for (absl::string_view p : absl::StrSplit(value, ',')) {
        int32_t v = 0;
        if (!absl::SimpleAtoi(p, &v) || v < 1) Usage("--checkpoints: positive integers");
        a.checkpoints.push_back(v);
      }
      if (!std::is_sorted(a.checkpoints.begin(), a.checkpoints.end())) {
        Usage("--checkpoints: increasing");
      }
    } else if (flag == "--methods") {
      a.methods.clear();
      for (absl::string_view p : absl::StrSplit(value, ',')) {
        absl::StatusOr<Generalization> g = ParseGeneralization(std::string_view(p.data(), p.size()));
        if (!g.ok()) Usage(std::string(g.status().message()));
        a.methods.push_back(*g);
      }
    } else if (flag == "--csv") {
      a.csv = value;
    } else {
      Usage("unknown flag " + flag);
    }
  }
  return a;
}

struct Outcome {
  std::vector<double> err;  // ||K - K*||_F per checkpoint; empty = failed
  bool moved_away = false;
  int verdict = -1;         // 1 at the expert, 0 not, -1 no diagnostic
  double step_norm = NAN;
  double solve_seconds = 0.0;
};

int Main(int argc, char** argv) {
  const Args args = Parse(argc, argv);
  const lqg::LqgSpec spec = args.lqg_case == "a" ? lqg::Spec2DIndependent() : lqg::Spec2DCoupled();
  const GainStructure structure =
      args.lqg_case == "a" ? GainStructure::kDiagonal : GainStructure::kFull;
  absl::StatusOr<Matrix> kstar = lqg::OptimalGain(spec);
  if (!kstar.ok()) Usage(std::string(kstar.status().message()));
  const Matrix k0 = -0.2 * Matrix::Identity(2, 2);
  const double start_error = (k0 - *kstar).norm();
  std::ofstream csv;
  if (!args.csv.empty()) {
    csv.open(args.csv);
    csv << "case,sigma2,data_seed,reward";
    for (int32_t c : args.checkpoints) csv << ",err_" << c;
    csv << ",moved_away,verdict,heldout_step_norm,solve_s\n";
  }
  std::printf("2D LQG case %s, K* = [%.5f %.5f; %.5f %.5f], ||K0 - K*||_F = %.4f, %s gain\n",
              args.lqg_case.c_str(), (*kstar)(0, 0), (*kstar)(0, 1), (*kstar)(1, 0),
              (*kstar)(1, 1), start_error,
              structure == GainStructure::kDiagonal ? "diagonal" : "full");
  const int32_t iterations = args.checkpoints.back();
  for (double s2 : args.sigma2) {
    // out[v][d]: v = 0 the true reward, v = 1.. the methods.
    std::vector<std::vector<Outcome>> out(args.methods.size() + 1);
    for (int32_t d = 0; d < args.datasets; ++d) {
      const uint64_t data_seed = args.seed + static_cast<uint64_t>(d);
      lqg::SamplingOptions so;
      so.num_episodes = 20;
      so.seed = data_seed;
      absl::StatusOr<ContinuousDataset> data =
          lqg::SampleEpisodes(spec, *kstar, s2 * Matrix::Identity(2, 2), so);
      if (!data.ok()) Usage(std::string(data.status().message()));
      std::vector<eval::BatchReward> rewards = {eval::LqgTrueReward(spec)};
      std::vector<Outcome> row(args.methods.size() + 1);
      for (size_t v = 0; v < args.methods.size(); ++v) {
        ContinuousCrIrlOptions co;
        co.covariance = s2 * Matrix::Identity(2, 2);
        co.gain = structure;
        co.knn.penalty.enabled = true;
        co.generalize.method = args.methods[v];
        absl::StatusOr<ContinuousCrIrlResult> cr = SolveContinuous(*data, co);
        if (!cr.ok()) {
          std::fprintf(stderr, "sigma2 %g data %llu %s: %s\n", s2,
                       static_cast<unsigned long long>(data_seed),
                       std::string(GeneralizationName(args.methods[v])).c_str(),
                       std::string(cr.status().message()).c_str());
          rewards.push_back(nullptr);
          continue;
        }
        Outcome& o = row[v + 1];
        o.solve_seconds = cr->summary.seconds.at("total");
        if (cr->summary.holdout.has_value() && cr->summary.holdout->available) {
          o.verdict = cr->summary.holdout->optimum_at_expert ? 1 : 0;
          o.step_norm = cr->summary.holdout->heldout_step_norm;
        }
        rewards.push_back(eval::KnnBatchReward(*cr->model));
      }
      for (size_t v = 0; v < rewards.size(); ++v) {
        if (!rewards[v]) continue;
        eval::LqgPolicyGradientOptions lo;
        lo.iterations = iterations;
        lo.policy_variance = s2;
        lo.structure = structure;
        lo.seed = args.seed + static_cast<uint64_t>(d) * 1000;
        absl::StatusOr<eval::LqgPolicyGradientResult> r =
            eval::TrainLqgPolicyGradient(spec, rewards[v], lo);
        if (!r.ok()) {
          std::fprintf(stderr, "learner failed: %s\n", std::string(r.status().message()).c_str());
          continue;
        }
        Outcome& o = row[v];
        for (int32_t c : args.checkpoints) o.err.push_back(r->curve[c].gain_error);
        o.moved_away = o.err.back() > start_error;
      }
      for (size_t v = 0; v < row.size(); ++v) {
        const std::string name =
            v == 0 ? "true" : std::string(GeneralizationName(args.methods[v - 1]));
        if (csv.is_open()) {
          csv << args.lqg_case << "," << s2 << "," << data_seed << "," << name;
          for (size_t c = 0; c < args.checkpoints.size(); ++c) {
            csv << "," << (row[v].err.empty() ? NAN : row[v].err[c]);
          }
          csv << "," << row[v].moved_away << "," << row[v].verdict << "," << row[v].step_norm
              << "," << row[v].solve_seconds << "\n";
          csv.flush();
        }
        out[v].push_back(row[v]);
      }
      std::fprintf(stderr, "sigma2 %g: data set %d of %d done\n", s2, d + 1, args.datasets);
    }
    // The summary, one markdown row per reward.
    std::printf("\nsigma^2 = %g, %d data sets (seeds %llu-%llu)\n", s2, args.datasets,
                static_cast<unsigned long long>(args.seed),
                static_cast<unsigned long long>(args.seed + args.datasets - 1));
    std::printf("| reward |");
    for (int32_t c : args.checkpoints) std::printf(" within, n = %d | median err n = %d |", c, c);
    std::printf(" moved away | said \"at\" | at & within | not at & not within | failed |\n");
    for (size_t v = 0; v < out.size(); ++v) {
      const std::string name =
          v == 0 ? "true reward" : std::string(GeneralizationName(args.methods[v - 1]));
      std::printf("| %s |", name.c_str());
      int failed = 0, away = 0, said_at = 0, at_within = 0, not_at_not_within = 0;
      for (size_t c = 0; c < args.checkpoints.size(); ++c) {
        int within = 0, total = 0;
        std::vector<double> errs;
        for (int32_t d = 0; d < args.datasets; ++d) {
          const Outcome& o = out[v][d];
          if (o.err.empty() || out[0][d].err.empty()) continue;
          ++total;
          errs.push_back(o.err[c]);
          within += o.err[c] <= out[0][d].err[c] + 0.05 ? 1 : 0;
        }
        std::sort(errs.begin(), errs.end());
        const size_t h = errs.size() / 2;
        const double median = errs.empty()         ? NAN
                              : errs.size() % 2 == 1 ? errs[h]
                                                     : 0.5 * (errs[h - 1] + errs[h]);
        if (v == 0) {
          std::printf(" - | %.3f |", median);
        } else {
          std::printf(" %d / %d | %.3f |", within, total, median);
        }
      }
      for (int32_t d = 0; d < args.datasets; ++d) {
        const Outcome& o = out[v][d];
        if (o.err.empty()) {
          ++failed;
          continue;
        }
        away += o.moved_away ? 1 : 0;
        if (v == 0 || out[0][d].err.empty()) continue;
        const bool within_last = o.err.back() <= out[0][d].err.back() + 0.05;
        said_at += o.verdict == 1 ? 1 : 0;
        at_within += o.verdict == 1 && within_last ? 1 : 0;
        not_at_not_within += o.verdict == 0 && !within_last ? 1 : 0;
      }
      if (v == 0) {
        std::printf(" %d | - | - | - | %d |\n", away, failed);
      } else {
        std::printf(" %d | %d | %d | %d | %d |\n", away, said_at, at_within, not_at_not_within,
                    failed);
      }
    }
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace
}  // namespace crirl

int main(int argc, char** argv) { return crirl::Main(argc, argv); }
