// The remote subcommands of `crirl`, talking to a crirl_server through the
// client library (client/lib/client.h):
//
//   upload     --trajectories F [--features F] [--num-states N] [--num-actions N]
//              [--gamma G] [--absorbing-state S] [--horizon H] [--metadata K=V]...
//   submit     --dataset ID [spec flags] [--seed N] [--label K=V]... [--request-id R]
//   status     --job J
//   watch      --job J [--wait SECONDS]
//   result     --job J [--format json|csv] [--out PATH] [--table PATH]
//   list       [--state S] [--dataset ID] [--page-size N] [--page-token T] [--all]
//   cancel     --job J
//   reward eval --job J --points P.csv [--out PATH]
//   run        upload flags + spec flags [--wait SECONDS] [--out PATH] [--table PATH]
//
// The spec flags are client/cli/spec_flags.h's (the same as `crirl solve`'s);
// every command takes the connection flags of client/cli/remote_flags.h
// (--server, --timeout, --token, --tls...). `--job J` may also be given as
// the first positional argument. Exit codes: client/cli/exit_codes.h;
// errors from the server print "crirl: error: CODE: message".
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "client/cli/choice_flag.h"
#include "client/cli/command_group.h"
#include "client/cli/continuous.h"
#include "client/cli/exit_codes.h"
#include "client/cli/remote_flags.h"
#include "client/cli/result_output.h"
#include "client/cli/spec_flags.h"
#include "client/cli/trajectory_input.h"
#include "client/cli/wire_text.h"
#include "client/lib/client.h"
#include "core/formats/continuous_csv.h"
#include "core/formats/csv.h"
#include "core/formats/reward_model_json.h"
#include "core/continuous/knn_reward.h"
#include "core/base/status_macros.h"
#include "proto/convert/job_state.h"
#include "proto/convert/stored_result.h"

namespace crirl::cli {
namespace {

using client::Client;
using convert::IsFinished;
constexpr auto StateName = convert::JobStateName;

// ---------------------------------------------------------------- arguments

// The connection flags of one subcommand (remote_flags.h; --wait set by
// watch and run).
using CommonArgs = RemoteFlags;

struct UploadArgs {
  std::string trajectories, features;
  int num_states = 0, num_actions = 0, absorbing_state = -1, horizon = 0;
  double gamma = 0.0;  // 0: the file's, else 0.99 (AddGammaFlag)
  const CLI::Option* gamma_flag = nullptr;
  std::vector<std::string> metadata;
  bool quiet = false;
  TrajectoryInputArgs input;
};

// submit / run: the solver flags (spec_flags.h) and the job's own.
struct SpecArgs {
  std::string dataset, request_id;
  std::vector<std::string> labels;
  SpecFlags flags;
};

struct ResultArgs {
  std::string format = "json", out = "-", table, model;
};

struct ListArgs {
  std::string state, dataset, page_token;
  int page_size = 0;
  bool all = false;
};

void AddCommon(CLI::App* app, CommonArgs* a) { AddRemoteFlags(app, a); }

void AddJob(CLI::App* app, std::string* job) {
  app->add_option("-j,--job,job", *job, "job id")->required();
}

void AddUpload(CLI::App* app, UploadArgs* a) {
  app->add_option("--trajectories", a->trajectories, TrajectoriesHelp())->required();
  AddTrajectoryInput(app, &a->input);
  app->add_option("--features", a->features, "state features CSV: state,f0,f1,... (default one-hot)");
  app->add_option("--num-states", a->num_states, "|S| (0 = max state id + 1)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--num-actions", a->num_actions, "|A| (0 = max action id + 1)")
      ->check(CLI::NonNegativeNumber);
  a->gamma_flag = AddGammaFlag(app, &a->gamma);
  app->add_option("--absorbing-state", a->absorbing_state, "absorbing state id, -1 for none")
      ->capture_default_str();
  app->add_option("--horizon", a->horizon, "informational horizon (0 = longest episode)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--metadata", a->metadata, "KEY=VALUE stored with the dataset (repeatable)");
}

void AddSpec(CLI::App* app, SpecArgs* a, bool with_dataset) {
  if (with_dataset) app->add_option("--dataset", a->dataset, "dataset id (from upload)")->required();
  AddSpecFlags(app, &a->flags);
  app->add_option("--label", a->labels, "KEY=VALUE label of the job (repeatable)");
  app->add_option("--request-id", a->request_id,
                  "idempotency key: resubmitting the same spec returns the same job");
}

void AddResultOutputs(CLI::App* app, ResultArgs* a, bool with_format) {
  if (with_format) {
    AddChoice(app, "--format", a->format, "json | csv (the reward table)", {"json", "csv"});
    app->add_option("--out", a->out, "write here (- = stdout)")->capture_default_str();
  } else {
    a->out.clear();
    app->add_option("--out", a->out, "write the JSON result here");
  }
  app->add_option("--table", a->table, "write the reward table CSV here");
  app->add_option("--model", a->model,
                  "continuous: write the kNN reward model JSON here (as crirl solve --model)");
}

absl::StatusOr<std::map<std::string, std::string>> ParsePairs(
    const std::string& flag, const std::vector<std::string>& items) {
  std::map<std::string, std::string> out;
  for (const std::string& item : items) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0) {
      return absl::InvalidArgumentError(flag + ": \"" + item + "\" is not KEY=VALUE");
    }
    out[item.substr(0, eq)] = item.substr(eq + 1);
  }
  return out;
}

// The wire spec of submit/run for a dataset with `header`.
absl::StatusOr<v1::JobSpec> BuildJobSpec(const SpecArgs& a, const std::string& dataset_id,
                                         const v1::DatasetHeader& header) {
  CRIRL_ASSIGN_OR_RETURN(v1::JobSpec spec, BuildSpec(a.flags, header));
  spec.set_dataset_id(dataset_id);
  CRIRL_ASSIGN_OR_RETURN(const auto labels, ParsePairs("--label", a.labels));
  for (const auto& [key, value] : labels) (*spec.mutable_labels())[key] = value;
  return spec;
}

absl::StatusOr<v1::JobState> ParseState(const std::string& name) {
  const std::string upper = absl::AsciiStrToUpper(name);
  v1::JobState state;
  if (v1::JobState_Parse("JOB_STATE_" + upper, &state) && state != v1::JOB_STATE_UNSPECIFIED) {
    return state;
  }
  return absl::InvalidArgumentError(
      "--state: \"" + name + "\" is not queued, running, succeeded, failed or cancelled");
}

// ---------------------------------------------------------------- commands

class Runner {
 public:
  explicit Runner(const CommonArgs& common) : common_(common) {}

  // Connects lazily; exits through FailRemote on error.
  absl::StatusOr<Client*> Get() {
    if (client_ == nullptr) {
      CRIRL_ASSIGN_OR_RETURN(client_, Connect(common_));
    }
    return client_.get();
  }
  int Fail(const absl::Status& st) const { return FailRemote(st, common_); }

  // What `call` returns on the connected client, or the connection error.
  template <typename Call>
  absl::StatusOr<v1::Job> JobCall(Call call) {
    absl::StatusOr<Client*> c = Get();
    if (!c.ok()) return c.status();
    return call(**c);
  }

  // Upload with a progress bar on a terminal for inputs over 1 MiB.
  absl::StatusOr<client::UploadResult> Upload(const UploadArgs& a, int* local_exit) {
    *local_exit = 0;
    if (absl::Status st = CheckGammaFlag(a.gamma_flag, a.gamma); !st.ok()) {
      *local_exit = Fail(st);
      return st;
    }
    if (std::optional<absl::StatusOr<client::UploadResult>> streamed = UploadStreaming(a, local_exit)) {
      return *std::move(streamed);
    }
    absl::StatusOr<formats::TrajectoryData> dataset =
        ReadTrajectoryInput(a.trajectories, a.input, a.num_states, a.num_actions, a.gamma, a.absorbing_state);
    if (!dataset.ok()) {
      *local_exit = Fail(dataset.status());
      return dataset.status();
    }
    const bool continuous = !formats::IsFinite(*dataset);
    if (continuous && (!a.features.empty() || a.absorbing_state >= 0)) {
      const absl::Status st = absl::InvalidArgumentError(absl::StrCat(
          a.features.empty() ? "--absorbing-state" : "--features", " applies to finite data only; ",
          a.trajectories, " holds continuous trajectories"));
      *local_exit = Fail(st);
      return st;
    }
    std::optional<Matrix> features;
    if (!a.features.empty()) {
      absl::StatusOr<Matrix> f = formats::ReadStateFeatures(a.features, a.num_states);
      if (!f.ok()) {
        *local_exit = Fail(f.status());
        return f.status();
      }
      // The server needs one row per state; local solve tolerates extra
      // rows, so say here what makes the two agree.
      const int32_t states = std::get<FiniteDataset>(*dataset).EffectiveNumStates();
      if (f->rows() != states) {
        const absl::Status st = absl::InvalidArgumentError(absl::StrCat(
            "--features: ", a.features, " has ", f->rows(), " rows, the data ", states, " states",
            f->rows() == states + 1
                ? absl::StrCat(" (a file of Discrete(", states, ") states: pass --num-states ", states + 1,
                               " --absorbing-state ", states, " to add the absorbing state)")
                : absl::StrCat(" (pass --num-states ", f->rows(), ")")));
        *local_exit = Fail(st);
        return st;
      }
      features = std::move(*f);
    }
    absl::StatusOr<std::map<std::string, std::string>> metadata =
        ParsePairs("--metadata", a.metadata);
    if (!metadata.ok()) {
      *local_exit = Fail(metadata.status());
      return metadata.status();
    }
    client::UploadOptions o;
    o.features = features ? &*features : nullptr;
    if (a.absorbing_state >= 0) o.absorbing_state = a.absorbing_state;
    o.horizon = a.horizon;
    o.metadata = std::move(*metadata);
    const bool tty = isatty(fileno(stderr)) && !a.quiet;
    bool drew = false;
    if (tty) {
      o.progress = [&drew](int64_t sent, int64_t total) {
        if (total < (int64_t{1} << 20)) return;
        drew = true;
        std::fprintf(stderr, "\rupload %s %s / %s MiB", Bar(static_cast<double>(sent) / total).c_str(),
                     Mib(sent).c_str(), Mib(total).c_str());
        std::fflush(stderr);
      };
    }
    CRIRL_ASSIGN_OR_RETURN(Client * c, Get());
    absl::StatusOr<client::UploadResult> result =
        continuous ? c->UploadContinuous(std::get<ContinuousDataset>(*dataset), o)
                   : c->UploadFinite(std::get<FiniteDataset>(*dataset), o);
    if (drew) std::fprintf(stderr, "\n");
    return result;
  }

  // crirl's own continuous CSV is sent while it is parsed (the file mapped,
  // never held as a dataset; the id and step count in the trailer). nullopt
  // when the input is anything else, or a flag would fail, so that Upload's
  // reading path reports every error in its order.
  std::optional<absl::StatusOr<client::UploadResult>> UploadStreaming(const UploadArgs& a,
                                                                      int* local_exit) {
    if (!a.features.empty() || a.absorbing_state >= 0) return std::nullopt;
    absl::StatusOr<std::map<std::string, std::string>> metadata =
        ParsePairs("--metadata", a.metadata);
    if (!metadata.ok()) return std::nullopt;
    std::unique_ptr<formats::ContinuousCsvStream> file =
        OpenTrajectoryStream(a.trajectories, a.input, a.num_states, a.num_actions, a.gamma);
    if (file == nullptr) return std::nullopt;
    absl::StatusOr<Client*> c = Get();
    if (!c.ok()) return c.status();
    formats::ContinuousCsvEpisodes& episodes = file->episodes();
    client::ContinuousStream stream;
    stream.state_dim = episodes.state_dim();
    stream.action_dim = episodes.action_dim();
    stream.gamma = file->gamma();
    if (a.horizon == 0) stream.longest_episode = episodes.LongestEpisode();
    absl::Status local;  // the file's error, if reading it failed
    stream.produce = [&](const auto& on_episode) {
      local = episodes.ReadEpisodes(on_episode);
      return local;
    };
    client::UploadOptions o;
    o.horizon = a.horizon;
    o.metadata = std::move(*metadata);
    const bool tty = isatty(fileno(stderr)) && !a.quiet;
    bool drew = false;
    if (tty) {
      // The total of the stream is not known: the bar shows the file read.
      const int64_t total = file->size_bytes();
      o.progress = [&drew, &episodes, total](int64_t, int64_t) {
        if (total < (int64_t{1} << 20)) return;
        drew = true;
        const int64_t read = episodes.bytes_read();
        std::fprintf(stderr, "\rupload %s %s / %s MiB read", Bar(static_cast<double>(read) / total).c_str(),
                     Mib(read).c_str(), Mib(total).c_str());
        std::fflush(stderr);
      };
    }
    absl::StatusOr<client::UploadResult> result = (*c)->UploadContinuousStream(stream, o);
    if (drew) std::fprintf(stderr, "\n");
    if (!local.ok() && !result.ok()) *local_exit = Fail(local);
    return result;
  }

  // Follows the job to its end; the exit code by its final state.
  int WatchToEnd(const std::string& job_id, bool quiet_lines) {
    absl::StatusOr<Client*> c = Get();
    if (!c.ok()) return Fail(c.status());
    const bool tty = isatty(fileno(stdout));
    bool drew = false;
    const absl::Status st = (*c)->Watch(job_id, [&](const v1::JobEvent& e) {
      if (tty) {
        std::printf("\r%s %-10s %-12s %-30.30s", Bar(e.progress()).c_str(), StateName(e.state()).c_str(),
                    e.phase().c_str(), e.message().c_str());
        std::fflush(stdout);
        drew = true;
      } else if (!quiet_lines) {
        std::printf("%lld %s %s %.3f %s\n", static_cast<long long>(e.sequence()),
                    StateName(e.state()).c_str(), e.phase().empty() ? "-" : e.phase().c_str(),
                    e.progress(), e.message().c_str());
        std::fflush(stdout);
      }
      return true;
    });
    if (drew) std::printf("\n");
    if (!st.ok()) return Fail(st);
    // The job itself says how (and why) it ended.
    absl::StatusOr<v1::Job> job = (*c)->GetJob(job_id);
    if (!job.ok()) return Fail(job.status());
    switch (job->state()) {
      case v1::JOB_STATE_SUCCEEDED:
        std::printf("job %s SUCCEEDED\n", job_id.c_str());
        return 0;
      case v1::JOB_STATE_FAILED: {
        const auto code = static_cast<absl::StatusCode>(job->error().code());
        std::cerr << "crirl: error: job " << job_id << " FAILED: " << absl::StatusCodeToString(code)
                  << ": " << NameTheFlag(absl::UnknownError(job->error().message())).message() << "\n";
        // The job's own error decides, as for `crirl solve` (e.g. 4 when the
        // data admits no selectable reward); a transport code of the job is
        // not the server being unavailable now.
        return FailedJobExitCode(code);
      }
      case v1::JOB_STATE_CANCELLED:
        std::cerr << "crirl: error: job " << job_id << " was cancelled\n";
        return 1;
      default:
        std::cerr << "crirl: error: the watch ended while job " << job_id << " is "
                  << StateName(job->state()) << "\n";
        return 1;
    }
  }

  int WriteResult(const std::string& job_id, const ResultArgs& a, bool json_to_out,
                  client::JobResult* out = nullptr) {
    absl::StatusOr<Client*> c = Get();
    if (!c.ok()) return Fail(c.status());
    absl::StatusOr<client::JobResult> r = (*c)->GetResult(job_id);
    if (!r.ok()) return Fail(r.status());
    if (!a.out.empty()) {
      absl::Status st;
      if (json_to_out && a.format == "json") {
        absl::StatusOr<nlohmann::json> doc = ResultJson(job_id, *r);
        st = doc.ok() ? WriteText(a.out, doc->dump(2) + "\n") : doc.status();
      } else {
        st = WriteTable(r->table, a.out);
      }
      if (!st.ok()) return Fail(st);
    }
    if (!a.table.empty()) {
      if (absl::Status st = WriteTable(r->table, a.table); !st.ok()) return Fail(st);
    }
    if (!a.model.empty()) {
      if (!r->header.has_continuous_model()) {
        return Fail(absl::FailedPreconditionError(
            "--model: the job's result has no continuous reward model (finite domain: use --table)"));
      }
      absl::StatusOr<KnnRewardModel> model = convert::ToKnnRewardModel(r->header.continuous_model());
      if (!model.ok()) return Fail(model.status());
      if (absl::Status st = formats::WriteRewardModelJson(*model, a.model); !st.ok()) return Fail(st);
    }
    if (out != nullptr) *out = std::move(*r);
    return 0;
  }

 private:
  const CommonArgs& common_;
  std::unique_ptr<Client> client_;
};

// A job's answer has bootstrap intervals (issue 25) when both ends come
// with one entry per point.
bool HasIntervals(const Client::RewardValues& v) {
  return v.rewards.size() > 0 && v.lower.size() == v.rewards.size() &&
         v.upper.size() == v.rewards.size();
}

// `reward eval --job`: the job's rewards (and intervals) at the points that
// were read (or the read's error), written with them by `write(values,
// sink)` to `out` (a path, or "-" for stdout).
template <typename Evaluate, typename Write>
int EvaluateAndWrite(Runner& r, const absl::Status& read, const std::string& out,
                     Evaluate evaluate, Write write) {
  if (!read.ok()) return Fail(read);
  absl::StatusOr<Client*> c = r.Get();
  if (!c.ok()) return r.Fail(c.status());
  const absl::StatusOr<Client::RewardValues> values = evaluate(**c);
  if (!values.ok()) return r.Fail(values.status());
  const absl::Status st = out == "-" ? write(*values, std::cout) : write(*values, out);
  if (!st.ok()) return Fail(st);
  return 0;
}

}  // namespace

struct RemoteState final : CommandGroup {
  CommonArgs upload_common, submit_common, status_common, watch_common, result_common,
      list_common, cancel_common, eval_common, run_common;
  UploadArgs upload, run_upload;
  SpecArgs submit, run_spec;
  std::string status_job, watch_job, result_job, cancel_job, eval_job, eval_model, eval_points,
      eval_out = "-";
  ResultArgs result, run_result;
  ListArgs list;
  bool json = false;  // status / list --json
  CLI::App *upload_cmd, *submit_cmd, *status_cmd, *watch_cmd, *result_cmd, *list_cmd, *cancel_cmd,
      *eval_cmd, *run_cmd;

  // A subcommand of `parent` on one job (-j/--job into *job) run by `run`;
  // the caller adds its own flags, then AddCommon.
  CLI::App* JobCommand(CLI::App& parent, const char* name, const char* description,
                       int (RemoteState::*run)(), std::string* job) {
    CLI::App* cmd =
        Runs(parent.add_subcommand(name, description), [this, run] { return (this->*run)(); });
    AddJob(cmd, job);
    return cmd;
  }

  int RunUpload();
  int RunSubmit();
  int RunStatus();
  int RunWatch();
  int RunResult();
  int RunList();
  int RunCancel();
  int RunEval();
  int RunRun();
};

std::unique_ptr<CommandGroup> AddRemoteCommands(CLI::App& app) {
  auto state = std::make_unique<RemoteState>();
  RemoteState& s = *state;
  s.upload_cmd = s.Runs(
      app.add_subcommand("upload", "Upload a trajectory CSV to a crirl_server"),
      [&s] { return s.RunUpload(); });
  AddUpload(s.upload_cmd, &s.upload);
  s.upload_cmd->add_flag("--quiet", s.upload.quiet, "print only the dataset id");
  AddCommon(s.upload_cmd, &s.upload_common);

  s.submit_cmd = s.Runs(
      app.add_subcommand("submit", "Queue a CR-IRL job on an uploaded dataset"),
      [&s] { return s.RunSubmit(); });
  AddSpec(s.submit_cmd, &s.submit, /*with_dataset=*/true);
  AddCommon(s.submit_cmd, &s.submit_common);

  s.status_cmd = s.JobCommand(app, "status", "Show a job", &RemoteState::RunStatus, &s.status_job);
  s.status_cmd->add_flag("--json", s.json, "print the job as JSON");
  AddCommon(s.status_cmd, &s.status_common);

  s.watch_cmd = s.JobCommand(app, "watch", "Follow a job's events until it finishes",
                               &RemoteState::RunWatch, &s.watch_job);
  s.watch_cmd->add_option("--wait", s.watch_common.wait, "give up after SECONDS (0 = never)")
      ->check(CLI::NonNegativeNumber);
  AddCommon(s.watch_cmd, &s.watch_common);

  s.result_cmd = s.JobCommand(app, "result", "Download a succeeded job's result",
                               &RemoteState::RunResult, &s.result_job);
  AddResultOutputs(s.result_cmd, &s.result, /*with_format=*/true);
  AddCommon(s.result_cmd, &s.result_common);

  s.list_cmd = s.Runs(
      app.add_subcommand("list", "List jobs"),
      [&s] { return s.RunList(); });
  s.list_cmd->add_option("--state", s.list.state, "queued | running | succeeded | failed | cancelled");
  s.list_cmd->add_option("--dataset", s.list.dataset, "only jobs of this dataset");
  s.list_cmd->add_option("--page-size", s.list.page_size, "jobs per page (0 = server default)")
      ->check(CLI::NonNegativeNumber);
  s.list_cmd->add_option("--page-token", s.list.page_token, "continue from a previous page");
  s.list_cmd->add_flag("--all", s.list.all, "follow every page");
  s.list_cmd->add_flag("--json", s.json, "print {\"jobs\": [...]} as JSON (no header line)");
  AddCommon(s.list_cmd, &s.list_common);

  s.cancel_cmd = s.JobCommand(app, "cancel", "Cancel a queued or running job",
                               &RemoteState::RunCancel, &s.cancel_job);
  AddCommon(s.cancel_cmd, &s.cancel_common);

  CLI::App* reward = app.add_subcommand("reward", "Query a recovered reward");
  reward->require_subcommand(1);
  s.eval_cmd = s.Runs(
      reward->add_subcommand("eval", "Evaluate R(s, a) at the points of a CSV"),
      [&s] { return s.RunEval(); });
  CLI::Option* eval_job = s.eval_cmd->add_option("-j,--job", s.eval_job, "job id (remote reward)");
  CLI::Option* eval_model = s.eval_cmd->add_option(
      "--model", s.eval_model,
      "continuous reward model JSON from solve --model/--out (local, instead of --job)");
  eval_job->excludes(eval_model);
  s.eval_cmd->add_option("--points", s.eval_points,
                         "CSV: state,action (finite --job) or state_0..,action_0..[,done] (continuous)")
      ->required();
  s.eval_cmd->add_option("--out", s.eval_out,
                         "write state,action,reward[,lower,upper] CSV here (- = stdout)")
      ->capture_default_str();
  AddCommon(s.eval_cmd, &s.eval_common);

  s.run_cmd = s.Runs(
      app.add_subcommand("run", "Upload, submit, watch and download in one go"),
      [&s] { return s.RunRun(); });
  AddUpload(s.run_cmd, &s.run_upload);
  AddSpec(s.run_cmd, &s.run_spec, /*with_dataset=*/false);
  AddResultOutputs(s.run_cmd, &s.run_result, /*with_format=*/false);
  s.run_cmd->add_option("--wait", s.run_common.wait, "give up watching after SECONDS (0 = never)")
      ->check(CLI::NonNegativeNumber);
  s.run_cmd->add_flag("--quiet", s.run_upload.quiet, "no progress, only the summary");
  AddCommon(s.run_cmd, &s.run_common);
  return state;
}


int RemoteState::RunUpload() {
  Runner r(upload_common);
  int local_exit = 0;
  absl::StatusOr<client::UploadResult> up = r.Upload(upload, &local_exit);
  if (local_exit != 0) return local_exit;
  if (!up.ok()) return r.Fail(up.status());
  if (upload.quiet) {
    std::printf("%s\n", up->dataset.dataset_id().c_str());
  } else {
    std::printf("dataset %s (%s): %lld episodes, %lld steps, %lld bytes\n",
                up->dataset.dataset_id().c_str(), up->created ? "created" : "already stored",
                static_cast<long long>(up->dataset.num_episodes()),
                static_cast<long long>(up->dataset.num_steps()),
                static_cast<long long>(up->dataset.size_bytes()));
  }
  return 0;
}

int RemoteState::RunSubmit() {
  Runner r(submit_common);
  absl::StatusOr<Client*> c = r.Get();
  if (!c.ok()) return r.Fail(c.status());
  // The dataset's domain decides the policy model (Boltzmann or Gaussian).
  absl::StatusOr<v1::DatasetInfo> info = (*c)->GetDataset(submit.dataset);
  if (!info.ok()) return r.Fail(info.status());
  absl::StatusOr<v1::JobSpec> spec = BuildJobSpec(submit, submit.dataset, info->header());
  if (!spec.ok()) return Fail(spec.status());
  absl::StatusOr<v1::Job> job = (*c)->Submit(*spec, submit.request_id);
  if (!job.ok()) return r.Fail(NameSpecFlag(job.status()));
  std::printf("%s\n", job->job_id().c_str());
  return 0;
}

int RemoteState::RunStatus() {
  Runner r(status_common);
  absl::StatusOr<v1::Job> job = r.JobCall([&](Client& c) { return c.GetJob(status_job); });
  if (!job.ok()) return r.Fail(job.status());
  if (json) {
    std::printf("%s\n", MessageJson(*job).c_str());
    return 0;
  }
  PrintJob(*job);
  return 0;
}

int RemoteState::RunWatch() {
  Runner r(watch_common);
  return r.WatchToEnd(watch_job, /*quiet_lines=*/false);
}

int RemoteState::RunResult() {
  Runner r(result_common);
  return r.WriteResult(result_job, result, /*json_to_out=*/true);
}

int RemoteState::RunList() {
  Runner r(list_common);
  client::ListJobsQuery q;
  if (!list.state.empty()) {
    absl::StatusOr<v1::JobState> state = ParseState(list.state);
    if (!state.ok()) return Fail(state.status());
    q.state = *state;
  }
  q.dataset_id = list.dataset;
  q.page_size = list.page_size;
  q.page_token = list.page_token;
  absl::StatusOr<Client*> c = r.Get();
  if (!c.ok()) return r.Fail(c.status());
  v1::ListJobsResponse all;
  if (!json) std::printf("JOB\tSTATE\tPHASE\tPROGRESS\tDATASET\tCREATED\n");
  for (;;) {
    absl::StatusOr<v1::ListJobsResponse> page = (*c)->ListJobs(q);
    if (!page.ok()) return r.Fail(page.status());
    if (json) {
      for (const v1::Job& job : page->jobs()) *all.add_jobs() = job;
      all.set_next_page_token(list.all ? "" : page->next_page_token());
      if (page->next_page_token().empty() || !list.all) break;
      q.page_token = page->next_page_token();
      continue;
    }
    for (const v1::Job& job : page->jobs()) {
      std::printf("%s\t%s\t%s\t%.0f%%\t%s\t%s\n", job.job_id().c_str(),
                  StateName(job.state()).c_str(), job.phase().empty() ? "-" : job.phase().c_str(),
                  100.0 * job.progress(), job.spec().dataset_id().c_str(),
                  TimestampText(job.create_time()).c_str());
    }
    if (page->next_page_token().empty()) break;
    if (!list.all) {
      std::fprintf(stderr, "more: --page-token %s\n", page->next_page_token().c_str());
      break;
    }
    q.page_token = page->next_page_token();
  }
  if (json) std::printf("%s\n", MessageJson(all).c_str());
  return 0;
}

int RemoteState::RunCancel() {
  Runner r(cancel_common);
  absl::StatusOr<v1::Job> job = r.JobCall([&](Client& c) { return c.Cancel(cancel_job); });
  if (!job.ok()) return r.Fail(job.status());
  std::printf("job %s: %s%s\n", job->job_id().c_str(), StateName(job->state()).c_str(),
              job->cancel_requested() && !IsFinished(job->state()) ? " (cancel requested)" : "");
  return 0;
}

int RemoteState::RunEval() {
  if (!eval_model.empty()) return RunRewardEvalModel(eval_model, eval_points, eval_out);
  if (eval_job.empty()) {
    std::cerr << "crirl: error: reward eval needs --job J (remote) or --model M (local)\n";
    return 2;
  }
  Runner r(eval_common);
  // Continuous points (state_0.., action_0.. columns, optionally done) query
  // the job's kNN model; a done column goes as query_ends, so the answer
  // equals `reward eval --model` on the job's model.
  if (absl::StatusOr<formats::TrajectoryFormat> kind = formats::DetectTrajectoryFormat(eval_points);
      kind.ok() && *kind == formats::TrajectoryFormat::kContinuous) {
    const absl::StatusOr<formats::ContinuousPoints> points = formats::ReadPoints(eval_points);
    return EvaluateAndWrite(
        r, points.status(), eval_out,
        [&](Client& c) {
          return c.EvaluateContinuousWithIntervals(eval_job, points->states, points->actions,
                                                   points->done);
        },
        [&](const Client::RewardValues& v, auto&& sink) {
          // A job with bootstrap intervals adds their ends as columns.
          return HasIntervals(v) ? formats::WriteEvaluatedPoints(points->states, points->actions,
                                                                 v.rewards, v.lower, v.upper, sink)
                                 : formats::WriteEvaluatedPoints(points->states, points->actions,
                                                                 v.rewards, sink);
        });
  }
  absl::StatusOr<formats::StateActionPairs> points = formats::ReadStateActionPairs(eval_points);
  if (!points.ok()) return Fail(points.status());
  const std::vector<int32_t>& states = points->states;
  const std::vector<int32_t>& actions = points->actions;
  absl::StatusOr<Client*> c = r.Get();
  if (!c.ok()) return r.Fail(c.status());
  absl::StatusOr<Client::RewardValues> values =
      (*c)->EvaluateFiniteWithIntervals(eval_job, states, actions);
  if (!values.ok()) return r.Fail(values.status());
  // A job with bootstrap intervals (issue 25) adds their ends as columns.
  const bool intervals = HasIntervals(*values);
  std::ostringstream out;
  out << (intervals ? "state,action,reward,lower,upper\n" : "state,action,reward\n");
  out.precision(17);
  for (size_t i = 0; i < states.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    out << states[i] << "," << actions[i] << "," << values->rewards(k);
    if (intervals) out << "," << values->lower(k) << "," << values->upper(k);
    out << "\n";
  }
  if (absl::Status st = WriteText(eval_out, out.str()); !st.ok()) return Fail(st);
  return 0;
}

int RemoteState::RunRun() {
  Runner r(run_common);
  const auto start = std::chrono::steady_clock::now();
  // Validate the spec flags before sending anything.
  // (The domain is the one the flags imply; the dataset's decides below.)
  v1::DatasetHeader implied;
  if (OtherDomainFlag(run_spec.flags, /*continuous=*/false).empty()) {
    implied.mutable_finite();
  } else {
    implied.mutable_continuous()->set_action_dim(
        std::max<int32_t>(1, static_cast<int32_t>(run_spec.flags.sigma.size())));
  }
  if (absl::StatusOr<v1::JobSpec> check = BuildJobSpec(run_spec, "", implied); !check.ok()) {
    return Fail(check.status());
  }
  int local_exit = 0;
  absl::StatusOr<client::UploadResult> up = r.Upload(run_upload, &local_exit);
  if (local_exit != 0) return local_exit;
  if (!up.ok()) return r.Fail(up.status());
  std::printf("crirl run: dataset %s (%s), %lld episodes, %lld steps\n",
              up->dataset.dataset_id().c_str(), up->created ? "created" : "already stored",
              static_cast<long long>(up->dataset.num_episodes()),
              static_cast<long long>(up->dataset.num_steps()));
  absl::StatusOr<v1::JobSpec> spec =
      BuildJobSpec(run_spec, up->dataset.dataset_id(), up->dataset.header());
  if (!spec.ok()) return Fail(spec.status());
  absl::StatusOr<Client*> c = r.Get();
  if (!c.ok()) return r.Fail(c.status());
  absl::StatusOr<v1::Job> job = (*c)->Submit(*spec, run_spec.request_id);
  if (!job.ok()) return r.Fail(NameSpecFlag(job.status()));
  std::printf("  job %s queued\n", job->job_id().c_str());
  std::fflush(stdout);
  if (int rc = r.WatchToEnd(job->job_id(), /*quiet_lines=*/run_upload.quiet); rc != 0) return rc;
  client::JobResult result;
  if (int rc = r.WriteResult(job->job_id(), run_result, /*json_to_out=*/true, &result); rc != 0) {
    return rc;
  }
  PrintDiagnostics(result.header, result.table);
  for (const std::string* path : {&run_result.out, &run_result.table, &run_result.model}) {
    if (!path->empty()) std::printf("  wrote %s\n", path->c_str());
  }
  std::printf("  total time: %.3f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return 0;
}

}  // namespace crirl::cli
