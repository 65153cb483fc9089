#include "client/cli/remote_runner.h"

#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "client/cli/exit_codes.h"
#include "client/cli/result_output.h"
#include "client/cli/spec_flags.h"
#include "core/base/status_macros.h"
#include "core/formats/continuous_csv.h"
#include "core/formats/csv.h"
#include "core/formats/reward_model_json.h"
#include "proto/convert/job_state.h"
#include "proto/convert/stored_result.h"

namespace crirl::cli {

using client::Client;
constexpr auto StateName = convert::JobStateName;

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

absl::StatusOr<client::UploadResult> RemoteRunner::Upload(const UploadArgs& a, int* local_exit) {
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
std::optional<absl::StatusOr<client::UploadResult>> RemoteRunner::UploadStreaming(
    const UploadArgs& a, int* local_exit) {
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

int RemoteRunner::WatchToEnd(const std::string& job_id, bool quiet_lines) {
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

int RemoteRunner::WriteResult(const std::string& job_id, const ResultArgs& a, bool json_to_out,
                              client::JobResult* out) {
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

}  // namespace crirl::cli
