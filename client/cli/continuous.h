// The continuous-domain side of the `crirl` command line:
//
//   solve  on continuous trajectories. main.cc's `solve` reads the header of
//          --trajectories: a column named state_<i> or action_<i> selects
//          the continuous solver (core/formats/continuous_csv.h), otherwise
//          the finite one. Shared flags: --trajectories, --theta, --gamma,
//          --criterion, --eco-r (model-free only), --eco-q-tolerance,
//          --eco-r-tolerance, --definiteness-ratio, --out, --quiet.
//          Continuous-only flags (an error on finite data):
//            --sigma S[,S...]     policy std per action component (one value
//                                 = every component); Sigma = diag(S^2); 1
//            --diagonal-gain      K = diag(theta) instead of a full gain
//            --policy linear|rbf  the policy model (linear); rbf = the
//                                 Gaussian RBF policy of eq. (5.8), scalar
//                                 actions, with --sigma one value and
//            --rbf-centres N      centres per state dimension on a grid over
//                                 the data's min/max (5)
//            --rbf-width W        delta (0 = 1 / (2 h^2), h the grid spacing)
//            --rbf-bias           a constant feature
//            --bc-ridge R         ridge of the closed-form fit (0)
//            --value-neighbors N  neighbours of the V estimate (10)
//            --value-bandwidth H  its kernel bandwidth (0 = median distance)
//            --neighbors K, --state-bandwidth S, --action-bandwidth A
//                                 the kNN extension (2, 4, 4)
//            --penalize, --alpha, --penalty-neighbors, --penalty-bandwidth
//                                 its soft penalisation (off, 0.5, 5, 4)
//            --max-samples N      refuse larger data (6000; O(n^3) solver)
//            --model PATH         write the reward model JSON alone
//          --out writes the continuous result JSON (reward_model_json.h).
//          The finite-only flags (--features, --num-states, --num-actions,
//          --eps, --l2, --occupancy, --unvisited-penalty, --absorbing-state,
//          --table) are an error on continuous data.
//   reward eval-model --model M --points P.csv [--out PATH|-]
//          evaluates a model file (or a continuous result file) at the
//          points (header state_0..,action_0..) and writes
//          state_0..,action_0..,reward (default: stdout).
//   lqg generate --out DIR [--dim 1|2] [--case a|b] [--episodes 20]
//          [--sigma2 1] [--seed 1]
//          expert trajectories of the thesis's LQG presets under the optimal
//          gain K* with Sigma = sigma2 I: DIR/trajectories.csv (with reward
//          and done), DIR/expert.json (K, theta, sigma2, spec) and
//          DIR/theta.csv (vec(K*), for solve --theta).
//   car generate --out DIR [--episodes 20] [--eps 0.1] [--seed 1] [--grid 301]
//          eps-noisy grid-DP expert of the Car on the Hill:
//          DIR/trajectories.csv and DIR/expert.json. Its gamma is 0.95: pass
//          --gamma 0.95 to solve.
//
// Exit codes are those of main.cc's header comment; in addition a dataset
// above --max-samples (ResourceExhausted) exits 3, like other invalid input.
#ifndef CRIRL_CLIENT_CLI_CONTINUOUS_H_
#define CRIRL_CLIENT_CLI_CONTINUOUS_H_

#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "core/formats/dataset_reader.h"

namespace crirl::cli {

// The values of main.cc's `solve` flags that also apply to continuous data.
struct SolveCommonArgs {
  std::string trajectories, theta, out;
  // The trajectories, read once by main through core/formats (any format).
  const formats::TrajectoryData* data = nullptr;
  double gamma = 0.99;
  std::string criterion = "tr-proj";
  std::string eco_r = "model-free";
  double eco_q_tolerance = 0.0;
  double eco_r_tolerance = 0.0;
  double definiteness_ratio = 0.1;
  std::string solver = "auto";
  double sdp_epsilon = 0.0;
  bool quiet = false;
};

// An option error or advice of the core ("state_bandwidth: ...", "loosen
// eco_q.relative_tolerance") rewritten to name the CLI flag that sets it
// ("--state-bandwidth (state_bandwidth): ...", "loosen --eco-q-tolerance").
absl::Status NameTheFlag(const absl::Status& st);

class ContinuousCommands {
 public:
  // Adds the continuous-only flags to `solve` and the subcommands above to
  // `app`. `reward eval-model` joins an existing `reward` subcommand (the
  // remote one), so construct this after AddRemoteCommands. Both must outlive
  // this object.
  ContinuousCommands(CLI::App& app, CLI::App& solve);
  ~ContinuousCommands();
  ContinuousCommands(const ContinuousCommands&) = delete;
  ContinuousCommands& operator=(const ContinuousCommands&) = delete;

  // After app.parse(), when `solve` was parsed: runs the continuous solver
  // and returns its exit code when the trajectories are continuous (or
  // returns an error code when continuous-only flags meet finite data);
  // nullopt when main.cc should run the finite solver (finite header, or a
  // file that cannot be opened, which the finite reader then reports).
  std::optional<int> RunSolve(const SolveCommonArgs& common);

  // After app.parse(): runs `reward eval-model`, `lqg generate` or `car
  // generate` if one was parsed, else nullopt.
  std::optional<int> Run();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// `reward eval-model` as a function, so that remote.cc's `reward eval` can
// offer it as `--model` (instead of `--job`). Returns the exit code.
int RunRewardEvalModel(const std::string& model_path, const std::string& points_path,
                       const std::string& out_path);

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_CONTINUOUS_H_
