// The continuous-domain tools of the `crirl` command line (`crirl solve`
// on continuous data is client/cli/solve.h):
//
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
// Exit codes: client/cli/exit_codes.h.
#ifndef CRIRL_CLIENT_CLI_CONTINUOUS_H_
#define CRIRL_CLIENT_CLI_CONTINUOUS_H_

#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>


namespace crirl::cli {

class ContinuousCommands {
 public:
  // Adds the subcommands above to `app`. `reward eval-model` joins an
  // existing `reward` subcommand (the remote one), so construct this after
  // AddRemoteCommands. `app` must outlive this object.
  explicit ContinuousCommands(CLI::App& app);
  ~ContinuousCommands();
  ContinuousCommands(const ContinuousCommands&) = delete;
  ContinuousCommands& operator=(const ContinuousCommands&) = delete;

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
