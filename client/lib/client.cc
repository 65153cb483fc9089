#include "client/lib/client.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <type_traits>
#include <utility>

#include <google/protobuf/io/coded_stream.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/support/byte_buffer.h>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "proto/convert/dataset.h"
#include "proto/convert/content_id.h"
#include "proto/convert/dataset_builder.h"
#include "proto/convert/upload_chunks.h"
#include "crirl/v1/store.pb.h"

namespace crirl::client {
namespace {

int64_t FieldBytes(int64_t message_bytes) {
  // tag (1 byte for field numbers < 16) + length varint + payload.
  return 1 +
         google::protobuf::io::CodedOutputStream::VarintSize64(
             static_cast<uint64_t>(message_bytes)) +
         message_bytes;
}

// Streams `header` and then the steps produced by `make_source()` (a callable
// `bool(Step*)` returning false after the last step) in chunks of about
// options.chunk_bytes. `add` appends a step of the right kind to a chunk.
template <typename Step, typename MakeSource>
absl::StatusOr<UploadResult> StreamUpload(v1::CrIrl::Stub* stub, grpc::ClientContext* context,
                                          const v1::DatasetHeader& header,
                                          const MakeSource& make_source,
                                          Step* (v1::StepChunk::*add)(),
                                          const UploadOptions& options) {
  auto drop_last = [](v1::StepChunk* chunk) {
    if constexpr (std::is_same_v<Step, v1::FiniteStep>) {
      chunk->mutable_finite_steps()->RemoveLast();
    } else {
      chunk->mutable_continuous_steps()->RemoveLast();
    }
  };
  v1::UploadDatasetRequest request;
  *request.mutable_header() = header;
  if (options.verify) {
    // The server builds the same canonical content; its id and step count
    // go in the header. The builder only hashes (no copy of the data). A
    // local conversion error is left to the server to report (with the
    // same message), so nothing is announced then.
    absl::StatusOr<convert::DatasetBuilder> builder =
        convert::DatasetBuilder::Create(header, convert::DatasetBuilder::Keep::kIdOnly);
    if (builder.ok()) {
      auto source = make_source();
      v1::StepChunk chunk;  // Clear() keeps its steps for reuse
      int64_t steps = 0;
      Step* step = (chunk.*add)();
      bool ok = true;
      while (ok && source(step)) {
        ++steps;
        if (steps % 4096 == 0) {
          ok = builder->Add(chunk).ok();
          chunk.Clear();
        }
        step = (chunk.*add)();
      }
      drop_last(&chunk);
      if (ok && builder->Add(chunk).ok()) {
        v1::DatasetInfo expected;
        if (builder->FinishBytes(&expected).ok()) {
          request.mutable_header()->set_expected_sha256(expected.dataset_id());
          request.mutable_header()->set_expected_num_steps(steps);
        }
      }
    }
  }
  const int64_t header_bytes = static_cast<int64_t>(request.ByteSizeLong());
  const int64_t chunk_bytes = std::max<int64_t>(1, options.chunk_bytes);

  // The exact total for progress reports: the same chunking, without
  // building the chunks.
  int64_t total_bytes = header_bytes;
  if (options.progress) {
    auto source = make_source();
    Step step;
    int64_t pending = 0;
    while (source(&step)) {
      pending += FieldBytes(static_cast<int64_t>(step.ByteSizeLong()));
      step.Clear();
      if (pending >= chunk_bytes) {
        total_bytes += FieldBytes(pending);
        pending = 0;
      }
    }
    if (pending > 0) total_bytes += FieldBytes(pending);
  }

  v1::UploadDatasetResponse response;
  std::unique_ptr<grpc::ClientWriter<v1::UploadDatasetRequest>> writer =
      stub->UploadDataset(context, &response);
  bool open = writer->Write(request);
  int64_t sent = header_bytes;
  if (options.progress) options.progress(sent, total_bytes);

  // One chunk message, lent to the request for each write and cleared
  // (keeping its step messages) for the next.
  request.Clear();
  auto chunk = std::make_unique<v1::StepChunk>();
  int64_t pending = 0;
  auto flush = [&] {
    request.set_allocated_chunk(chunk.release());
    sent += FieldBytes(pending);  // == request.ByteSizeLong(), without a pass over the steps
    open = writer->Write(request);
    if (options.progress) options.progress(std::min(sent, total_bytes), total_bytes);
    chunk.reset(request.release_chunk());
    chunk->Clear();
    pending = 0;
  };
  auto source = make_source();
  while (open) {
    Step* step = ((*chunk).*add)();
    if (!source(step)) {
      drop_last(chunk.get());  // the last add made an empty step
      break;
    }
    pending += FieldBytes(static_cast<int64_t>(step->ByteSizeLong()));
    if (pending >= chunk_bytes) flush();
  }
  if (open && pending > 0) flush();
  if (open) writer->WritesDone();
  // When a write failed the server has already answered (e.g. a validation
  // error): Finish returns its status.
  const grpc::Status status = writer->Finish();
  if (!status.ok()) return FromGrpcStatus(status);
  UploadResult result;
  result.dataset = std::move(*response.mutable_dataset());
  result.created = response.created();
  return result;
}

}  // namespace

absl::Status FromGrpcStatus(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
}

absl::Status ClientOptions::Validate() const {
  if (timeout.count() < 0) return absl::InvalidArgumentError("timeout: must be >= 0");
  if (watch_timeout.count() < 0) return absl::InvalidArgumentError("watch_timeout: must be >= 0");
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return absl::InvalidArgumentError("tls_cert_file and tls_key_file: give both or neither");
  }
  if (token.find_first_of("\r\n") != std::string::npos) {
    return absl::InvalidArgumentError("token: must not contain line breaks");
  }
  if (max_message_bytes <= 0 || max_message_bytes > std::numeric_limits<int>::max()) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_message_bytes: ", max_message_bytes, " must be in [1, 2^31)"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<Client>> Client::Connect(const std::string& target,
                                                        const ClientOptions& options) {
  if (target.empty()) return absl::InvalidArgumentError("target: required (host:port)");
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(static_cast<int>(options.max_message_bytes));
  args.SetMaxSendMessageSize(static_cast<int>(options.max_message_bytes));
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (options.tls || !options.tls_ca_file.empty() || !options.tls_cert_file.empty()) {
    grpc::SslCredentialsOptions ssl;
    auto read = [](const std::string& flag, const std::string& path) -> absl::StatusOr<std::string> {
      std::ifstream in(path, std::ios::binary);
      if (!in) return absl::InvalidArgumentError(absl::StrCat(flag, ": cannot read '", path, "'"));
      std::ostringstream out;
      out << in.rdbuf();
      return out.str();
    };
    if (!options.tls_ca_file.empty()) {
      CRIRL_ASSIGN_OR_RETURN(ssl.pem_root_certs, read("tls_ca_file", options.tls_ca_file));
    }
    if (!options.tls_cert_file.empty()) {
      CRIRL_ASSIGN_OR_RETURN(ssl.pem_cert_chain, read("tls_cert_file", options.tls_cert_file));
      CRIRL_ASSIGN_OR_RETURN(ssl.pem_private_key, read("tls_key_file", options.tls_key_file));
    }
    credentials = grpc::SslCredentials(ssl);
  }
  std::shared_ptr<grpc::Channel> channel = grpc::CreateCustomChannel(target, credentials, args);
  if (channel == nullptr) {
    return absl::InvalidArgumentError("target: cannot create a channel to \"" + target + "\"");
  }
  return std::unique_ptr<Client>(
      new Client(target, options, channel, v1::CrIrl::NewStub(channel)));
}

Client::Client(std::string target, const ClientOptions& options,
               std::shared_ptr<grpc::Channel> channel, std::unique_ptr<v1::CrIrl::Stub> stub)
    : target_(std::move(target)),
      options_(options),
      channel_(std::move(channel)),
      stub_(std::move(stub)) {}

void Client::SetDeadline(grpc::ClientContext* context, std::chrono::milliseconds timeout) const {
  if (timeout.count() > 0) context->set_deadline(std::chrono::system_clock::now() + timeout);
  if (!options_.token.empty()) context->AddMetadata("authorization", "Bearer " + options_.token);
}

template <typename Request, typename Response>
absl::StatusOr<Response> Client::Call(
    grpc::Status (v1::CrIrl::Stub::*method)(grpc::ClientContext*, const Request&, Response*),
    const Request& request) {
  grpc::ClientContext context;
  SetDeadline(&context, options_.timeout);
  Response response;
  if (grpc::Status st = (stub_.get()->*method)(&context, request, &response); !st.ok()) {
    return FromGrpcStatus(st);
  }
  return response;
}

void ClientOptions::FromEnvironment() {
  if (!token.empty()) return;
  if (const char* env = std::getenv("CRIRL_TOKEN"); env != nullptr) token = env;
}

namespace {

// A request naming one dataset, or one job.
template <typename Request>
Request ForDataset(const std::string& dataset_id) {
  Request request;
  request.set_dataset_id(dataset_id);
  return request;
}
template <typename Request>
Request ForJob(const std::string& job_id) {
  Request request;
  request.set_job_id(job_id);
  return request;
}

convert::UploadHeaderOptions HeaderOptions(const UploadOptions& options) {
  convert::UploadHeaderOptions h;
  h.features = options.features;
  h.absorbing_state = options.absorbing_state;
  h.horizon = options.horizon;
  h.metadata = options.metadata;
  return h;
}

}  // namespace

absl::StatusOr<UploadResult> Client::UploadFinite(const FiniteDataset& dataset,
                                                  const UploadOptions& options) {
  const v1::DatasetHeader header = convert::ToFiniteHeader(dataset, HeaderOptions(options));
  auto make_source = [&dataset] {
    return [source = convert::FiniteStepSource(dataset)](v1::FiniteStep* out) mutable {
      return source.Next(out);
    };
  };
  grpc::ClientContext context;
  SetDeadline(&context, options_.timeout);
  return StreamUpload<v1::FiniteStep>(stub_.get(), &context, header, make_source,
                                      &v1::StepChunk::add_finite_steps, options);
}

absl::StatusOr<UploadResult> Client::UploadContinuous(const ContinuousDataset& dataset,
                                                      const UploadOptions& options) {
  absl::StatusOr<v1::DatasetHeader> header =
      convert::ToContinuousHeader(dataset, HeaderOptions(options));
  if (!header.ok()) return header.status();
  auto make_source = [&dataset] {
    return [source = convert::ContinuousStepSource(dataset)](v1::ContinuousStep* out) mutable {
      return source.Next(out);
    };
  };
  grpc::ClientContext context;
  SetDeadline(&context, options_.timeout);
  return StreamUpload<v1::ContinuousStep>(stub_.get(), &context, *header, make_source,
                                          &v1::StepChunk::add_continuous_steps, options);
}

namespace {

template <typename Message>
grpc::ByteBuffer Serialized(const Message& message) {
  grpc::ByteBuffer buffer;
  bool own = false;
  (void)grpc::SerializationTraits<Message>::Serialize(message, &buffer, &own);
  return buffer;
}

}  // namespace

absl::StatusOr<UploadResult> Client::UploadContinuousStream(const ContinuousStream& stream,
                                                            const UploadOptions& options) {
  ContinuousDataset shape;  // the header's fields; no episodes
  shape.state_dim = stream.state_dim;
  shape.action_dim = stream.action_dim;
  shape.gamma = stream.gamma;
  convert::UploadHeaderOptions header_options = HeaderOptions(options);
  if (header_options.horizon == 0) {
    header_options.horizon = static_cast<int32_t>(stream.longest_episode);
  }
  CRIRL_ASSIGN_OR_RETURN(v1::DatasetHeader header,
                         convert::ToContinuousHeader(shape, header_options));
  if (shape.state_dim < 1 || shape.action_dim < 1) {
    return absl::InvalidArgumentError("state_dim, action_dim: both must be >= 1");
  }
  if (options.horizon == 0 && stream.longest_episode < 1) {
    return absl::InvalidArgumentError(
        "longest_episode: needed (>= 1) for the header's horizon when options.horizon is 0");
  }
  convert::ContentHasher hasher;
  hasher.Update(convert::ContentPrefix(header));

  grpc::ClientContext context;
  SetDeadline(&context, options_.timeout);
  const grpc::internal::RpcMethod method(
      "/crirl.v1.CrIrl/UploadDataset", grpc::internal::RpcMethod::CLIENT_STREAMING, channel_);
  grpc::ByteBuffer response_bytes;
  std::unique_ptr<grpc::ClientWriter<grpc::ByteBuffer>> writer(
      grpc::internal::ClientWriterFactory<grpc::ByteBuffer>::Create(channel_.get(), method,
                                                                   &context, &response_bytes));
  v1::UploadDatasetRequest request;
  *request.mutable_header() = header;
  bool open = writer->Write(Serialized(request));
  int64_t sent = static_cast<int64_t>(request.ByteSizeLong());
  if (options.progress) options.progress(sent, 0);

  convert::ContinuousChunkEncoder chunker(
      stream.state_dim, stream.action_dim,
      static_cast<size_t>(std::max<int64_t>(1, options.chunk_bytes)));
  auto flush = [&] {
    const std::string_view bytes = chunker.Take(&hasher);
    grpc::Slice slice(bytes.data(), bytes.size());
    grpc::ByteBuffer chunk(&slice, 1);
    sent += static_cast<int64_t>(chunk.Length());
    open = writer->Write(chunk);
    if (options.progress) options.progress(sent, 0);
  };
  int64_t episodes = 0;
  int64_t longest = 0;
  // The write failed: the server has answered (Finish says what).
  const absl::Status closed = absl::AbortedError("the server ended the upload");
  absl::Status produced = stream.produce([&](const ContinuousEpisodeRows& rows) -> absl::Status {
    longest = std::max(longest, rows.num_steps);
    if (chunker.Add(rows, episodes++)) flush();
    return open ? absl::OkStatus() : closed;
  });
  if (produced.ok() && options.horizon == 0 && longest != stream.longest_episode) {
    produced = absl::InternalError(absl::StrCat(
        "upload: the longest episode has ", longest, " steps, but ", stream.longest_episode,
        " were announced as the horizon; nothing was stored"));
  }
  if (!produced.ok() && open) {
    // A local error: cancel, so that the server stores nothing.
    context.TryCancel();
    (void)writer->Finish();
    return produced;
  }
  if (open && !chunker.empty()) flush();
  if (open && options.verify && chunker.num_steps() > 0) {
    v1::UploadDatasetRequest trailer;
    CRIRL_ASSIGN_OR_RETURN(*trailer.mutable_trailer()->mutable_expected_sha256(),
                           hasher.Finish());
    trailer.mutable_trailer()->set_expected_num_steps(chunker.num_steps());
    open = writer->Write(Serialized(trailer));
  }
  if (open) writer->WritesDone();
  const grpc::Status status = writer->Finish();
  if (!status.ok()) return FromGrpcStatus(status);
  if (!produced.ok()) {  // a write failed, yet the server says OK
    return absl::InternalError("upload: the stream broke before the last step was sent");
  }
  v1::UploadDatasetResponse response;
  if (!grpc::SerializationTraits<v1::UploadDatasetResponse>::Deserialize(&response_bytes,
                                                                          &response)
           .ok()) {
    return absl::DataLossError("upload: the server's response does not parse");
  }
  UploadResult result;
  result.dataset = std::move(*response.mutable_dataset());
  result.created = response.created();
  return result;
}

absl::StatusOr<v1::DatasetInfo> Client::GetDataset(const std::string& dataset_id) {
  return Call(&v1::CrIrl::Stub::GetDataset, ForDataset<v1::GetDatasetRequest>(dataset_id));
}

absl::StatusOr<v1::ListDatasetsResponse> Client::ListDatasets(int32_t page_size,
                                                              const std::string& page_token) {
  v1::ListDatasetsRequest request;
  request.set_page_size(page_size);
  request.set_page_token(page_token);
  return Call(&v1::CrIrl::Stub::ListDatasets, request);
}

absl::Status Client::DeleteDataset(const std::string& dataset_id) {
  return Call(&v1::CrIrl::Stub::DeleteDataset, ForDataset<v1::DeleteDatasetRequest>(dataset_id))
      .status();
}

absl::StatusOr<v1::Job> Client::Submit(const v1::JobSpec& spec, const std::string& request_id) {
  v1::SubmitJobRequest request;
  *request.mutable_spec() = spec;
  request.set_request_id(request_id);
  return Call(&v1::CrIrl::Stub::SubmitJob, request);
}

absl::StatusOr<v1::Job> Client::GetJob(const std::string& job_id) {
  return Call(&v1::CrIrl::Stub::GetJob, ForJob<v1::GetJobRequest>(job_id));
}

absl::StatusOr<v1::ListJobsResponse> Client::ListJobs(const ListJobsQuery& query) {
  v1::ListJobsRequest request;
  request.set_state(query.state);
  request.set_dataset_id(query.dataset_id);
  request.set_page_size(query.page_size);
  request.set_page_token(query.page_token);
  return Call(&v1::CrIrl::Stub::ListJobs, request);
}

absl::StatusOr<v1::Job> Client::Cancel(const std::string& job_id) {
  return Call(&v1::CrIrl::Stub::CancelJob, ForJob<v1::CancelJobRequest>(job_id));
}

absl::Status Client::Delete(const std::string& job_id) {
  return Call(&v1::CrIrl::Stub::DeleteJob, ForJob<v1::DeleteJobRequest>(job_id)).status();
}

absl::Status Client::Watch(const std::string& job_id,
                           const std::function<bool(const v1::JobEvent&)>& on_event,
                           int64_t after_sequence) {
  grpc::ClientContext context;
  SetDeadline(&context, options_.watch_timeout);
  v1::WatchJobRequest request;
  request.set_job_id(job_id);
  request.set_after_sequence(after_sequence);
  std::unique_ptr<grpc::ClientReader<v1::JobEvent>> reader = stub_->WatchJob(&context, request);
  v1::JobEvent event;
  bool stopped = false;
  while (reader->Read(&event)) {
    if (!on_event(event)) {
      stopped = true;
      context.TryCancel();
      break;
    }
  }
  const grpc::Status status = reader->Finish();
  if (stopped) return absl::OkStatus();
  return FromGrpcStatus(status);
}

absl::StatusOr<JobResult> Client::GetResult(const std::string& job_id, int32_t rows_per_chunk) {
  grpc::ClientContext context;
  SetDeadline(&context, options_.timeout);
  v1::GetResultRequest request;
  request.set_job_id(job_id);
  request.set_rows_per_chunk(rows_per_chunk);
  std::unique_ptr<grpc::ClientReader<v1::ResultChunk>> reader =
      stub_->GetResult(&context, request);

  JobResult result;
  bool have_header = false;
  int64_t next_row = 0;
  absl::Status local;  // a malformed stream; the first problem sticks
  v1::ResultChunk chunk;
  while (local.ok() && reader->Read(&chunk)) {
    if (chunk.has_header()) {
      if (have_header) {
        local = absl::DataLossError("result stream: a second header");
        break;
      }
      have_header = true;
      result.header = std::move(*chunk.mutable_header());
      if (result.header.num_states() > 0) {
        result.table.resize(result.header.num_states(), result.header.num_actions());
      }
    } else if (chunk.has_table_rows()) {
      const v1::RewardTableRows& rows = chunk.table_rows();
      if (!have_header || rows.first_state() != next_row ||
          next_row + rows.rows_size() > result.table.rows()) {
        local = absl::DataLossError(absl::StrCat("result stream: rows from state ",
                                                 rows.first_state(), " where row ", next_row,
                                                 " was expected"));
        break;
      }
      for (const v1::FeatureRow& row : rows.rows()) {
        if (row.values_size() != result.table.cols()) {
          local = absl::DataLossError(absl::StrCat("result stream: row ", next_row, " has ",
                                                   row.values_size(), " values, expected ",
                                                   result.table.cols()));
          break;
        }
        for (int a = 0; a < row.values_size(); ++a) result.table(next_row, a) = row.values(a);
        ++next_row;
      }
    }
  }
  if (!local.ok()) context.TryCancel();
  const grpc::Status status = reader->Finish();
  if (!local.ok()) return local;
  if (!status.ok()) return FromGrpcStatus(status);
  if (!have_header) return absl::DataLossError("result stream: no header");
  if (next_row != result.table.rows()) {
    return absl::DataLossError(absl::StrCat("result stream: ", next_row, " of ",
                                            result.table.rows(), " table rows"));
  }
  return result;
}

namespace {

v1::EvaluateRewardRequest FiniteRequest(const std::string& job_id,
                                        const std::vector<int32_t>& states,
                                        const std::vector<int32_t>& actions) {
  v1::EvaluateRewardRequest request;
  request.set_job_id(job_id);
  request.mutable_states()->Add(states.begin(), states.end());
  request.mutable_actions()->Add(actions.begin(), actions.end());
  return request;
}

v1::EvaluateRewardRequest ContinuousRequest(const std::string& job_id, ConstMatrixRef states,
                                            ConstMatrixRef actions,
                                            const std::vector<uint8_t>& ends) {
  v1::EvaluateRewardRequest request;
  request.set_job_id(job_id);
  for (Eigen::Index r = 0; r < states.rows(); ++r) {
    for (Eigen::Index q = 0; q < states.cols(); ++q) request.add_query_states(states(r, q));
  }
  for (Eigen::Index r = 0; r < actions.rows(); ++r) {
    for (Eigen::Index q = 0; q < actions.cols(); ++q) request.add_query_actions(actions(r, q));
  }
  // The server checks the values (0-2) and the count.
  for (uint8_t e : ends) request.add_query_ends(static_cast<v1::TransitionEnd>(e));
  return request;
}

Vector ToVector(const google::protobuf::RepeatedField<double>& f) {
  Vector v(f.size());
  for (int i = 0; i < f.size(); ++i) v(i) = f[i];
  return v;
}

}  // namespace

absl::StatusOr<Vector> Client::EvaluateFinite(const std::string& job_id,
                                              const std::vector<int32_t>& states,
                                              const std::vector<int32_t>& actions) {
  return Evaluate(FiniteRequest(job_id, states, actions));
}

absl::StatusOr<Client::RewardValues> Client::EvaluateFiniteWithIntervals(
    const std::string& job_id, const std::vector<int32_t>& states,
    const std::vector<int32_t>& actions) {
  return EvaluateWithIntervals(FiniteRequest(job_id, states, actions));
}

absl::StatusOr<Vector> Client::EvaluateContinuous(const std::string& job_id,
                                                  ConstMatrixRef states,
                                                  ConstMatrixRef actions,
                                                  const std::vector<uint8_t>& ends) {
  return Evaluate(ContinuousRequest(job_id, states, actions, ends));
}

absl::StatusOr<Client::RewardValues> Client::EvaluateContinuousWithIntervals(
    const std::string& job_id, ConstMatrixRef states, ConstMatrixRef actions,
    const std::vector<uint8_t>& ends) {
  return EvaluateWithIntervals(ContinuousRequest(job_id, states, actions, ends));
}

absl::StatusOr<Vector> Client::Evaluate(const v1::EvaluateRewardRequest& request) {
  absl::StatusOr<v1::EvaluateRewardResponse> response =
      Call(&v1::CrIrl::Stub::EvaluateReward, request);
  if (!response.ok()) return response.status();
  return ToVector(response->rewards());
}

absl::StatusOr<Client::RewardValues> Client::EvaluateWithIntervals(
    const v1::EvaluateRewardRequest& request) {
  absl::StatusOr<v1::EvaluateRewardResponse> response =
      Call(&v1::CrIrl::Stub::EvaluateReward, request);
  if (!response.ok()) return response.status();
  return RewardValues{ToVector(response->rewards()), ToVector(response->lower()),
                      ToVector(response->upper())};
}

}  // namespace crirl::client
