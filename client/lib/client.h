// C++ client of the crirl.v1.CrIrl service: a StatusOr API over the gRPC
// stubs that speaks core types (datasets in, reward tables out). Every error
// is the server's gRPC status as an absl::Status with the same code and
// message (UNAVAILABLE when the server cannot be reached, DEADLINE_EXCEEDED
// when the call's timeout passed).
//
// Thread-safe: calls may be made concurrently from several threads.
#ifndef CRIRL_CLIENT_LIB_CLIENT_H_
#define CRIRL_CLIENT_LIB_CLIENT_H_

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/continuous/continuous_dataset.h"
#include "core/finite/trajectory.h"
#include "crirl/v1/crirl.grpc.pb.h"
#include "crirl/v1/crirl.pb.h"

namespace crirl::client {

struct ClientOptions {
  // Deadline of every call except Watch (unary calls, uploads, result
  // downloads); 0 = none.
  std::chrono::milliseconds timeout{30000};
  // Deadline of a Watch call; 0 = until the job finishes.
  std::chrono::milliseconds watch_timeout{0};
  // Largest message the client accepts (and sends).
  int64_t max_message_bytes = int64_t{16} << 20;
  // Bearer token sent as "authorization: Bearer <token>" on every call
  // ("" = none). FromEnvironment() fills it from CRIRL_TOKEN.
  std::string token;
  // TLS: when `tls` (or tls_ca_file is set), the channel is TLS-secured;
  // tls_ca_file is a PEM bundle of the CAs to trust ("" = the system's).
  // tls_cert_file / tls_key_file: a client certificate for mutual TLS.
  bool tls = false;
  std::string tls_ca_file;
  std::string tls_cert_file, tls_key_file;
  absl::Status Validate() const;
  // token from CRIRL_TOKEN when `token` is empty.
  void FromEnvironment();
};

// Called after each streamed chunk: bytes sent so far and the total.
using UploadProgress = std::function<void(int64_t bytes_sent, int64_t total_bytes)>;

struct UploadOptions {
  // Finite only: num_states x F policy features (borrowed; null = one-hot).
  const Matrix* features = nullptr;
  // Finite only: the absorbing state id.
  std::optional<int32_t> absorbing_state;
  // Informational; 0 = the longest episode.
  int32_t horizon = 0;
  std::map<std::string, std::string> metadata;
  UploadProgress progress;
  // Steps are streamed in chunks of at most about this many bytes. The
  // server parses one message at a time (a message object per step, about 4x
  // the wire size for continuous steps), so small chunks keep its memory
  // low; 256 KiB messages still cost nothing measurable per message.
  int64_t chunk_bytes = int64_t{1} << 18;
  // Upload integrity: compute the content id and the step count locally
  // (the same canonical conversion the server uses) and send them in the
  // header, so the server refuses (DATA_LOSS) an upload that arrived
  // different. Costs one extra pass over the data (hashing, no copy).
  bool verify = true;
};

// A continuous dataset produced while it is sent (UploadContinuousStream),
// e.g. a file parsed episode by episode.
struct ContinuousStream {
  int32_t state_dim = 0;
  int32_t action_dim = 0;
  double gamma = 0.99;
  // The length of the longest episode `produce` will give, known before the
  // first (e.g. from a scan of the file): the header's horizon when
  // UploadOptions::horizon is 0 (then required: InvalidArgument before
  // anything is sent without it). An upload whose episodes turn out
  // otherwise is cancelled (Internal).
  int64_t longest_episode = 0;
  // Calls on_episode for every episode in order and returns OK, or the
  // first error (its own or on_episode's).
  std::function<absl::Status(const std::function<absl::Status(const ContinuousEpisodeRows&)>&
                                 on_episode)>
      produce;
};

struct UploadResult {
  v1::DatasetInfo dataset;  // dataset.dataset_id() is the content id
  bool created = false;     // false: the same content was already stored
};

// A job's result, assembled from the GetResult stream.
struct JobResult {
  v1::ResultHeader header;  // summary, theta, visited rewards, model
  Matrix table;             // finite: num_states x num_actions; else empty
};

struct ListJobsQuery {
  v1::JobState state = v1::JOB_STATE_UNSPECIFIED;  // UNSPECIFIED = all
  std::string dataset_id;                          // "" = all
  int32_t page_size = 0;                           // 0 = server default
  std::string page_token;
};

class Client {
 public:
  // Creates a channel to `target` ("host:port", any gRPC target syntax).
  // Connection is lazy: an unreachable server shows up as UNAVAILABLE on
  // the first call. InvalidArgument for an empty target or bad options.
  static absl::StatusOr<std::unique_ptr<Client>> Connect(const std::string& target,
                                                         const ClientOptions& options = {});

  // Streams the dataset: a header (sizes, gamma, features, absorbing state,
  // metadata) then the steps in chunks. num_states / num_actions 0 (unknown)
  // are sent as the effective sizes (max id + 1).
  absl::StatusOr<UploadResult> UploadFinite(const FiniteDataset& dataset,
                                            const UploadOptions& options = {});
  // `features` and `absorbing_state` of `options` must be unset.
  absl::StatusOr<UploadResult> UploadContinuous(const ContinuousDataset& dataset,
                                                const UploadOptions& options = {});
  // The same upload of a dataset that is produced while it is sent: each
  // chunk goes out as soon as `stream.produce` has given its steps, so
  // reading, hashing and the server's work overlap. With options.verify the
  // content id and step count are announced in the trailer (a server older
  // than the trailer ignores it and does not check). An error of
  // `stream.produce` cancels the call, so the server stores nothing, and is
  // returned as it is. options.progress gets (bytes sent, 0): the total is
  // not known in advance. The same content id as UploadContinuous of the
  // same episodes.
  absl::StatusOr<UploadResult> UploadContinuousStream(const ContinuousStream& stream,
                                                      const UploadOptions& options = {});
  absl::StatusOr<v1::DatasetInfo> GetDataset(const std::string& dataset_id);
  absl::StatusOr<v1::ListDatasetsResponse> ListDatasets(int32_t page_size = 0,
                                                        const std::string& page_token = "");
  absl::Status DeleteDataset(const std::string& dataset_id);

  // `request_id` (optional, <= 128 chars) makes the submission idempotent.
  absl::StatusOr<v1::Job> Submit(const v1::JobSpec& spec, const std::string& request_id = "");
  absl::StatusOr<v1::Job> GetJob(const std::string& job_id);
  absl::StatusOr<v1::ListJobsResponse> ListJobs(const ListJobsQuery& query = {});
  absl::StatusOr<v1::Job> Cancel(const std::string& job_id);
  absl::Status Delete(const std::string& job_id);

  // Calls `on_event` for each event (stored ones after `after_sequence`,
  // then live ones) until the job finishes (OK) or `on_event` returns false
  // (OK, the call is cancelled).
  absl::Status Watch(const std::string& job_id,
                     const std::function<bool(const v1::JobEvent&)>& on_event,
                     int64_t after_sequence = 0);

  // FailedPrecondition unless the job SUCCEEDED. DataLoss if the stream is
  // malformed (rows missing, out of order or of the wrong width).
  absl::StatusOr<JobResult> GetResult(const std::string& job_id, int32_t rows_per_chunk = 0);
  // R(states[i], actions[i]) of a finite job's reward table.
  absl::StatusOr<Vector> EvaluateFinite(const std::string& job_id,
                                        const std::vector<int32_t>& states,
                                        const std::vector<int32_t>& actions);
  // EvaluateFinite with the job's bootstrap intervals (issue 25): lower and
  // upper are empty when the job has none.
  struct RewardValues {
    Vector rewards, lower, upper;
  };
  absl::StatusOr<RewardValues> EvaluateFiniteWithIntervals(const std::string& job_id,
                                                           const std::vector<int32_t>& states,
                                                           const std::vector<int32_t>& actions);
  // R(states.row(i), actions.row(i)) of a continuous job's kNN reward model,
  // evaluated on the server. `ends` (empty, or one per row) says how each
  // transition ends, as the points CSV's done column: 0 continues, 1 enters
  // the absorbing state, 2 another terminal state (EvaluateRewardRequest.
  // query_ends; the model's terminal rewards then apply).
  absl::StatusOr<Vector> EvaluateContinuous(const std::string& job_id, ConstMatrixRef states,
                                            ConstMatrixRef actions,
                                            const std::vector<uint8_t>& ends = {});
  // The same with the job's bootstrap interval at each point (lower / upper
  // empty when the job has none), as EvaluateFiniteWithIntervals.
  absl::StatusOr<RewardValues> EvaluateContinuousWithIntervals(
      const std::string& job_id, ConstMatrixRef states, ConstMatrixRef actions,
      const std::vector<uint8_t>& ends = {});

  const std::string& target() const { return target_; }

 private:
  absl::StatusOr<Vector> Evaluate(const v1::EvaluateRewardRequest& request);
  absl::StatusOr<RewardValues> EvaluateWithIntervals(const v1::EvaluateRewardRequest& request);
  Client(std::string target, const ClientOptions& options, std::shared_ptr<grpc::Channel> channel,
         std::unique_ptr<v1::CrIrl::Stub> stub);
  // Sets the call's deadline (0 = none) and its authorization metadata.
  void SetDeadline(grpc::ClientContext* context, std::chrono::milliseconds timeout) const;
  // One unary call under options_.timeout: the response, or the call's
  // status (FromGrpcStatus).
  template <typename Request, typename Response>
  absl::StatusOr<Response> Call(grpc::Status (v1::CrIrl::Stub::*method)(grpc::ClientContext*,
                                                                          const Request&,
                                                                          Response*),
                                const Request& request);

  const std::string target_;
  const ClientOptions options_;
  const std::shared_ptr<grpc::Channel> channel_;  // for calls on raw bytes
  const std::unique_ptr<v1::CrIrl::Stub> stub_;
};

// gRPC status -> absl::Status (same code and message).
absl::Status FromGrpcStatus(const grpc::Status& status);

}  // namespace crirl::client

#endif  // CRIRL_CLIENT_LIB_CLIENT_H_
