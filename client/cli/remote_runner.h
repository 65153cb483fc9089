// The connected side of the remote subcommands of `crirl` (client/cli/
// remote.cc): one crirl_server connection per command, opened on first use
// from the connection flags (remote_flags.h), and the steps several commands
// share: upload a trajectory file with a progress bar (upload, run), follow a
// job to its end (watch, run) and write a result (result, run).
#ifndef CRIRL_CLIENT_CLI_REMOTE_RUNNER_H_
#define CRIRL_CLIENT_CLI_REMOTE_RUNNER_H_

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/cli/remote_flags.h"
#include "client/cli/trajectory_input.h"
#include "client/lib/client.h"

namespace crirl::cli {

// The flags of `upload` and `run` that describe the trajectory file.
struct UploadArgs {
  std::string trajectories, features;
  int num_states = 0, num_actions = 0, absorbing_state = -1, horizon = 0;
  double gamma = 0.0;  // 0: the file's, else 0.99 (AddGammaFlag)
  const CLI::Option* gamma_flag = nullptr;
  std::vector<std::string> metadata;
  bool quiet = false;
  TrajectoryInputArgs input;
};

// Where `result` and `run` write the job's result.
struct ResultArgs {
  std::string format = "json", out = "-", table, model;
};

// Parses the KEY=VALUE items of a repeatable `flag` (--metadata, --label);
// an item without "=" or with an empty key is INVALID_ARGUMENT naming it.
absl::StatusOr<std::map<std::string, std::string>> ParsePairs(
    const std::string& flag, const std::vector<std::string>& items);

class RemoteRunner {
 public:
  explicit RemoteRunner(const RemoteFlags& common) : common_(common) {}

  // Connects lazily; exits through FailRemote on error.
  absl::StatusOr<client::Client*> Get() {
    if (client_ == nullptr) {
      absl::StatusOr<std::unique_ptr<client::Client>> c = Connect(common_);
      if (!c.ok()) return c.status();
      client_ = *std::move(c);
    }
    return client_.get();
  }
  int Fail(const absl::Status& st) const { return FailRemote(st, common_); }

  // What `call` returns on the connected client, or the connection error.
  template <typename Call>
  absl::StatusOr<v1::Job> JobCall(Call call) {
    absl::StatusOr<client::Client*> c = Get();
    if (!c.ok()) return c.status();
    return call(**c);
  }

  // Upload with a progress bar on a terminal for inputs over 1 MiB. A local
  // error (the file, a flag) is reported here and its exit code set in
  // *local_exit; a remote one is returned for the caller's Fail.
  absl::StatusOr<client::UploadResult> Upload(const UploadArgs& a, int* local_exit);

  // Follows the job to its end; the exit code by its final state.
  int WatchToEnd(const std::string& job_id, bool quiet_lines);

  // Downloads the job's result and writes it where `a` says (the JSON to
  // a.out when json_to_out and a.format is json, else the table); the result
  // into *out when given. The exit code.
  int WriteResult(const std::string& job_id, const ResultArgs& a, bool json_to_out,
                  client::JobResult* out = nullptr);

 private:
  std::optional<absl::StatusOr<client::UploadResult>> UploadStreaming(const UploadArgs& a,
                                                                      int* local_exit);

  const RemoteFlags& common_;
  std::unique_ptr<client::Client> client_;
};

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_REMOTE_RUNNER_H_
