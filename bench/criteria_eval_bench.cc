// Which second-order criterion gives the reward that teaches best? (issue 6,
// docs/algorithm.md "Criteria compared"). For each criterion, CR-IRL on
// expert data, then forward RL on the recovered reward, measured on the TRUE
// reward:
//   Taxi (thesis 5.2.1): eps in {0, 0.1}, 100 episodes, REINFORCE (Adam
//     lr 0.008, 100 episodes/iteration, theta0 = 0, thesis features), exact
//     undiscounted 100-step return at iterations 30 and 150.
//   2D LQG case (a) (thesis 5.3.5): 20 trajectories, Sigma = 0.01 I, diagonal
//     gain; REINFORCE (lr 0.002, 100 episodes, 600 iterations, k0 = -0.2) on
//     the kNN-extended reward; final ||K - K*|| and expected return.
// Run: build/bench/criteria_eval_bench [taxi|lqg] [num_seeds]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/continuous/continuous_crirl.h"
#include "core/crirl.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/eval/finite_policy_gradient.h"
#include "core/eval/lqg_policy_gradient.h"
#include "core/eval/metrics.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"

namespace crirl {
namespace {

struct Method {
  std::string name;
  Criterion criterion;
  double ratio;
};

const std::vector<Method>& Methods() {
  static const auto* m = new std::vector<Method>{
      {"tr-proj", Criterion::kTraceProjection, 0.1},
      {"tr-heu r=0.1", Criterion::kTraceHeuristic, 0.1},
      {"tr-heu r=0.5", Criterion::kTraceHeuristic, 0.5},
      {"tr-opt", Criterion::kTraceOpt, 0.1},
      {"me-opt", Criterion::kMaxEigenvalueOpt, 0.1}};
  return *m;
}

std::string Ci(const std::vector<double>& v) {
  if (v.empty()) return "-";
  auto ci = eval::MeanConfidenceInterval(Eigen::Map<const Vector>(v.data(), static_cast<Eigen::Index>(v.size())));
  char buf[96];
  if (!ci.ok() || !std::isfinite(ci->half_width)) {
    std::snprintf(buf, sizeof buf, "%.2f (n=%zu)", v[0], v.size());
  } else {
    std::snprintf(buf, sizeof buf, "%.2f +- %.2f (n=%zu)", ci->mean, ci->half_width, v.size());
  }
  return buf;
}

void RunTaxi(int seeds) {
  const Matrix features = taxi::Features();
  for (double eps : {0.0, 0.1}) {
    taxi::ExpertOptions eo;
    eo.eps = eps;
    auto expert = taxi::MakeExpert(eo);
    auto learner = BoltzmannPolicy::Create(features, taxi::kNumActions, 0.0);
    std::printf("\nTaxi eps %.1f (expert return over 100 steps: see true reward row)\n", eps);
    std::printf("| reward | return @30 | return @150 | failures |\n|---|---|---|---|\n");
    std::vector<std::pair<std::string, Matrix>> none;
    for (int m = -1; m < static_cast<int>(Methods().size()); ++m) {
      std::vector<double> r30, r150;
      std::string failures;
      for (int seed = 1; seed <= seeds; ++seed) {
        Matrix table;
        if (m < 0) {
          table = expert->mdp.reward;
        } else {
          SamplingOptions so;
          so.num_episodes = 100;
          so.horizon = taxi::kHorizon;
          so.seed = 1000 + seed;
          auto data = SampleEpisodes(expert->mdp, expert->policy, so);
          data->num_states = taxi::kNumStates;
          data->num_actions = taxi::kNumActions;
          CrIrlOptions o;
          o.eps = eps;
          o.selection.criterion = Methods()[m].criterion;
          o.selection.definiteness_ratio = Methods()[m].ratio;
          o.completion.absorbing_state = taxi::kAbsorbingState;
          auto r = SolveFinite(*data, &features, o);
          if (!r.ok()) {
            failures += std::string(absl::StatusCodeToString(r.status().code())) + " ";
            continue;
          }
          table = *r->table;
        }
        eval::FinitePolicyGradientOptions po;
        po.iterations = 150;
        po.eval_every = 30;
        po.seed = seed;
        auto run = eval::TrainFinitePolicyGradient(expert->mdp, table, *learner, &expert->policy,
                                                   po);
        if (!run.ok()) {
          failures += "train ";
          continue;
        }
        for (const auto& rec : run->curve) {
          if (rec.iteration == 30) r30.push_back(rec.true_return.undiscounted);
          if (rec.iteration == 150) r150.push_back(rec.true_return.undiscounted);
        }
      }
      std::printf("| %s | %s | %s | %s |\n", m < 0 ? "true reward" : Methods()[m].name.c_str(),
                  Ci(r30).c_str(), Ci(r150).c_str(), failures.empty() ? "-" : failures.c_str());
      std::fflush(stdout);
    }
  }
}

void RunLqg(int seeds) {
  const lqg::LqgSpec spec = lqg::Spec2DIndependent();
  auto gain = lqg::OptimalGain(spec);
  std::printf("\n2D LQG case (a), 20 trajectories, Sigma = 0.01 I, diagonal gain\n");
  std::printf("| reward | final ||K - K*|| | final return | failures |\n|---|---|---|---|\n");
  for (int m = -1; m < static_cast<int>(Methods().size()); ++m) {
    std::vector<double> err, ret;
    std::string failures;
    for (int seed = 1; seed <= seeds; ++seed) {
      eval::BatchReward reward;
      std::optional<KnnRewardModel> model;
      if (m < 0) {
        reward = eval::LqgTrueReward(spec);
      } else {
        lqg::SamplingOptions so;
        so.num_episodes = 20;
        so.seed = 500 + seed;
        auto data = lqg::SampleEpisodes(spec, *gain, 0.01 * Matrix::Identity(2, 2), so);
        ContinuousCrIrlOptions o;
        o.covariance = 0.01 * Matrix::Identity(2, 2);
        o.gain = GainStructure::kDiagonal;
        o.selection.criterion = Methods()[m].criterion;
        o.selection.definiteness_ratio = Methods()[m].ratio;
        auto r = SolveContinuous(*data, o);
        if (!r.ok()) {
          failures += std::string(absl::StatusCodeToString(r.status().code())) + " ";
          continue;
        }
        model = std::move(r->model);
        const KnnRewardModel* mp = &*model;
        reward = [mp](ConstMatrixRef s, ConstMatrixRef a) { return mp->Evaluate(s, a); };
      }
      eval::LqgPolicyGradientOptions po;
      po.structure = GainStructure::kDiagonal;
      po.seed = seed;
      auto run = eval::TrainLqgPolicyGradient(spec, reward, po);
      if (!run.ok()) {
        failures += "train ";
        continue;
      }
      err.push_back(run->curve.back().gain_error);
      ret.push_back(run->curve.back().expected_return);
    }
    std::printf("| %s | %s | %s | %s |\n", m < 0 ? "true reward" : Methods()[m].name.c_str(),
                Ci(err).c_str(), Ci(ret).c_str(), failures.empty() ? "-" : failures.c_str());
    std::fflush(stdout);
  }
}

}  // namespace
}  // namespace crirl

int main(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "all";
  const int seeds = argc > 2 ? std::atoi(argv[2]) : 3;
  if (what == "taxi" || what == "all") crirl::RunTaxi(seeds);
  if (what == "lqg" || what == "all") crirl::RunLqg(seeds);
  return 0;
}
