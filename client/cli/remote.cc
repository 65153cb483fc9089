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
// errors from the server print "crirl: error: CODE: message". The steps that
// talk to the server (upload, watch to the end, write a result) are
// client/cli/remote_runner.h's.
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
#include "client/cli/remote_runner.h"
#include "client/cli/result_output.h"
#include "client/cli/spec_flags.h"
#include "client/cli/trajectory_input.h"
#include "client/cli/wire_text.h"
#include "client/lib/client.h"
#include "core/formats/continuous_csv.h"
#include "core/formats/csv.h"
#include "core/base/status_macros.h"
#include "proto/convert/job_state.h"

namespace crirl::cli {
namespace {

using client::Client;
using convert::IsFinished;
constexpr auto StateName = convert::JobStateName;

// ---------------------------------------------------------------- arguments

// The connection flags of one subcommand (remote_flags.h; --wait set by
// watch and run).
using CommonArgs = RemoteFlags;

// submit / run: the solver flags (spec_flags.h) and the job's own.
struct SpecArgs {
  std::string dataset, request_id;
  std::vector<std::string> labels;
  SpecFlags flags;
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
int EvaluateAndWrite(RemoteRunner& r, const absl::Status& read, const std::string& out,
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
  RemoteRunner r(upload_common);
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
  RemoteRunner r(submit_common);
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
  RemoteRunner r(status_common);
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
  RemoteRunner r(watch_common);
  return r.WatchToEnd(watch_job, /*quiet_lines=*/false);
}

int RemoteState::RunResult() {
  RemoteRunner r(result_common);
  return r.WriteResult(result_job, result, /*json_to_out=*/true);
}

int RemoteState::RunList() {
  RemoteRunner r(list_common);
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
  RemoteRunner r(cancel_common);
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
  RemoteRunner r(eval_common);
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
  RemoteRunner r(run_common);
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
