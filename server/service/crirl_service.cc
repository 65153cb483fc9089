// Over 500 lines by choice: one handler per RPC of crirl.v1.CrIrl, each a
// few lines over the shared Handle() (log line, authentication, tenant
// scope, status conversion); the upload's streaming checks are the longest.
#include "server/service/crirl_service.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <google/protobuf/arena.h>
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/util/time_util.h>
#include <grpcpp/impl/codegen/proto_utils.h>
#include <grpcpp/support/byte_buffer.h>
#include <grpcpp/support/method_handler.h>
#include <spdlog/spdlog.h>

#include <exception>
#include <new>
#include <stdexcept>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/continuous/continuous_crirl.h"
#include "proto/convert/dataset_builder.h"
#include "proto/convert/job_state.h"
#include "server/jobs/safe_log.h"
#include "server/service/rpc_log.h"
#include "server/service/status_convert.h"
#include "server/service/upload_stream.h"

namespace crirl::service {
namespace {

// Rows of a streamed reward table are capped so one chunk stays near 1 MiB
// whatever the client asked for: clients keep gRPC's default receive limit
// (4 MiB) usable.
constexpr int64_t kMaxResultChunkBytes = int64_t{1} << 20;
constexpr int32_t kDefaultRowsPerChunk = 1024;

// Page tokens are opaque to clients: web-safe base64 of "<kind>:<last id>",
// so a token of one list cannot be replayed on another and junk is rejected.
// A listing's page holds at most this many bytes of rows (however large the
// rows are, e.g. their labels), so that it stays well within gRPC's default
// 4 MiB receive limit of every client; a page cut short by it says so with
// a next_page_token like any other.
constexpr size_t kMaxPageBytes = size_t{2} << 20;

// A tokens generation no authenticator reaches (StillAuthenticated then
// checks the caller again).
constexpr uint64_t kNoTokenGeneration = ~uint64_t{0};

// Moves `rows` into `page` until it holds `page_size` rows or adding the next
// would pass kMaxPageBytes (the first row always goes in). True when rows
// are left over: another page follows.
template <typename Row>
bool FillPage(std::vector<Row>& rows, int32_t page_size,
              google::protobuf::RepeatedPtrField<Row>* page) {
  size_t bytes = 0;
  size_t taken = 0;
  for (Row& row : rows) {
    const size_t size = row.ByteSizeLong();
    if (taken == static_cast<size_t>(page_size) || (taken > 0 && bytes + size > kMaxPageBytes)) {
      break;
    }
    bytes += size;
    ++taken;
    *page->Add() = std::move(row);
  }
  return taken < rows.size();
}

std::string EncodePageToken(const std::string& kind, const std::string& last_id) {
  return absl::WebSafeBase64Escape(kind + ":" + last_id);
}

absl::StatusOr<std::string> DecodePageToken(const std::string& kind, const std::string& token) {
  if (token.empty()) return std::string();
  std::string raw;
  const std::string prefix = kind + ":";
  if (!absl::WebSafeBase64Unescape(token, &raw) || !absl::StartsWith(raw, prefix) ||
      raw.size() == prefix.size()) {
    return absl::InvalidArgumentError(
        "page_token: not a token returned by " + kind +
        " listing (pass the next_page_token of the previous page, or \"\" to start over)");
  }
  return raw.substr(prefix.size());
}

// One page of a listing of `kind` ("jobs", "datasets"): `fetch(after,
// limit)` reads at most `limit` rows past the page token's cursor; it is
// asked for one row more than the page holds, which tells whether another
// page follows, and then `cursor_of(last row of the page)` is the cursor of
// the next_page_token.
template <typename Row, typename Fetch, typename CursorOf>
absl::Status ListPage(const std::string& kind, int32_t page_size, const std::string& page_token,
                      Fetch fetch, CursorOf cursor_of,
                      google::protobuf::RepeatedPtrField<Row>* page,
                      std::string* next_page_token) {
  CRIRL_ASSIGN_OR_RETURN(const std::string after, DecodePageToken(kind, page_token));
  CRIRL_ASSIGN_OR_RETURN(std::vector<Row> rows, fetch(after, page_size + 1));
  if (FillPage(rows, page_size, page)) {
    *next_page_token = EncodePageToken(kind, cursor_of(*page->rbegin()));
  }
  return absl::OkStatus();
}

// Ids are server-made ("job-" + 16 hex, "sha256:" + 64 hex): anything much
// longer is refused before it reaches the store or a message.
constexpr size_t kMaxIdBytes = 256;

absl::Status RequireId(const std::string& field, const std::string& value) {
  if (value.empty()) return absl::InvalidArgumentError(field + ": required");
  if (value.size() > kMaxIdBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", value.size(), " bytes, at most ", kMaxIdBytes));
  }
  return absl::OkStatus();
}

bool PastDeadline(const grpc::ServerContext* context) {
  return std::chrono::system_clock::now() > context->deadline();
}

// Why a streaming call stopped early, as the caller should see it.
absl::Status InterruptedStatus(const grpc::ServerContext* context, const std::string& what) {
  if (PastDeadline(context)) return absl::DeadlineExceededError("deadline passed " + what);
  return absl::CancelledError("call cancelled " + what);
}

// Runs a handler body; an exception (allocation failure in a library, a
// bug) becomes a typed status instead of gRPC's bare UNKNOWN.
template <typename Body>
absl::Status Guarded(Body body) {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError("out of memory while handling the request");
  } catch (const std::length_error& e) {
    return absl::ResourceExhaustedError(
        absl::StrCat("a request size is beyond what the server can allocate (", e.what(), ")"));
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("unexpected error: ", e.what()));
  }
}

}  // namespace

absl::Status ServiceOptions::Validate() const {
  if (max_dataset_bytes <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_dataset_bytes: ", max_dataset_bytes, " must be > 0"));
  }
  if (max_message_bytes <= 0 || max_message_bytes > std::numeric_limits<int>::max()) {
    return absl::InvalidArgumentError(absl::StrCat("max_message_bytes: ", max_message_bytes,
                                                   " must be in [1, 2^31)"));
  }
  if (max_watch_streams_per_tenant < 0 || max_uploads_per_tenant < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_watch_streams_per_tenant / max_uploads_per_tenant: ", max_watch_streams_per_tenant,
        " / ", max_uploads_per_tenant, " must be >= 0 (0 = no cap)"));
  }
  if (default_page_size <= 0 || max_page_size <= 0 || default_page_size > max_page_size) {
    return absl::InvalidArgumentError(absl::StrCat(
        "default_page_size: ", default_page_size, " must be in [1, max_page_size = ",
        max_page_size, "]"));
  }
  return absl::OkStatus();
}

void ConfigureServerBuilder(const ServiceOptions& options, grpc::ServerBuilder* builder) {
  builder->SetMaxReceiveMessageSize(static_cast<int>(options.max_message_bytes));
}

CrIrlServiceImpl::CrIrlServiceImpl(jobs::JobStore* store, jobs::JobManager* manager,
                                   const ServiceOptions& options)
    : store_(store),
      manager_(manager),
      options_(options),
      watch_streams_("open WatchJob streams", "--max-watch-streams-per-tenant",
                     options.max_watch_streams_per_tenant),
      uploads_("uploads in progress", "--max-uploads-per-tenant",
               options.max_uploads_per_tenant) {
  // UploadDataset reads raw messages and parses them itself: the generated
  // reader's Read() returns false for an unparseable message exactly as for
  // the end of the stream, which would store a truncated dataset. Method 0
  // is UploadDataset (the order of crirl.proto).
  MarkMethodStreamed(
      0, new grpc::internal::ClientStreamingHandler<CrIrlServiceImpl, grpc::ByteBuffer,
                                                    grpc::ByteBuffer>(
             [](CrIrlServiceImpl* service, grpc::ServerContext* context,
                grpc::ServerReader<grpc::ByteBuffer>* reader, grpc::ByteBuffer* response) {
               return service->UploadDatasetRaw(context, reader, response);
             },
             this));
}

absl::StatusOr<Principal> CrIrlServiceImpl::Caller(const grpc::ServerContext& context,
                                                   RpcLogTenant set_tenant) const {
  CRIRL_ASSIGN_OR_RETURN(Principal who, Authenticate(options_.auth, context));
  set_tenant(who.tenant);
  return who;
}

template <typename Body>
grpc::Status CrIrlServiceImpl::Handle(const char* method, const grpc::ServerContext& context,
                                      const char* id_kind, const std::string& id, Body body) {
  RpcLog log(method, options_.metrics);
  if (id_kind != nullptr) log.SetId(id_kind, id);
  return log.Finish(Guarded([&]() -> absl::Status {
    CRIRL_ASSIGN_OR_RETURN(const Principal who,
                           Caller(context, [&](const std::string& t) { log.SetTenant(t); }));
    if constexpr (std::is_invocable_v<Body, const Principal&, RpcLog&>) {
      return body(who, log);
    } else {
      return body(who);
    }
  }));
}

void CrIrlServiceImpl::BeginShutdown() { shutting_down_.store(true); }

absl::StatusOr<int32_t> CrIrlServiceImpl::PageSize(int32_t requested) const {
  if (requested < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("page_size: ", requested, " is negative (0 means the default, ",
                     options_.default_page_size, ")"));
  }
  if (requested == 0) return options_.default_page_size;
  return std::min(requested, options_.max_page_size);
}

// ------------------------------------------------------------------ datasets

grpc::Status CrIrlServiceImpl::UploadDataset(grpc::ServerContext* context,
                                             grpc::ServerReader<v1::UploadDatasetRequest>* reader,
                                             v1::UploadDatasetResponse* response) {
  // Not reached: the constructor routes the method to UploadDatasetRaw.
  return grpc::Status(grpc::StatusCode::UNIMPLEMENTED, "UploadDataset: raw handler expected");
}

grpc::Status CrIrlServiceImpl::UploadDatasetRaw(grpc::ServerContext* context,
                                                grpc::ServerReader<grpc::ByteBuffer>* reader,
                                                grpc::ByteBuffer* response) {
  RpcLog log("UploadDataset", options_.metrics);
  std::string id;
  v1::UploadDatasetResponse message;
  absl::Status status = Guarded([&]() -> absl::Status {
    CRIRL_ASSIGN_OR_RETURN(const Principal who,
                           Caller(*context, [&](const std::string& t) { log.SetTenant(t); }));
    return DoUpload(who, context, reader, &message, &id);
  });
  log.SetId("dataset", id);
  if (status.ok()) {
    bool own = false;
    const grpc::Status serialized =
        grpc::SerializationTraits<v1::UploadDatasetResponse>::Serialize(message, response, &own);
    if (!serialized.ok()) status = absl::InternalError("cannot serialize the response");
  }
  return log.Finish(status);
}

absl::Status CrIrlServiceImpl::DoUpload(const Principal& who, grpc::ServerContext* context,
                                        grpc::ServerReader<grpc::ByteBuffer>* reader,
                                        v1::UploadDatasetResponse* response,
                                        std::string* dataset_id) {
  // One message at a time lives on the arena (its steps are allocated in a
  // few blocks, not one by one), and is dropped once the builder has
  // appended its steps to the content bytes.
  google::protobuf::ArenaOptions arena_options;
  arena_options.start_block_size = 64 << 10;
  arena_options.max_block_size = 1 << 20;
  google::protobuf::Arena arena(arena_options);
  CRIRL_ASSIGN_OR_RETURN(const StreamLimits::Slot slot, uploads_.Acquire(who.tenant));
  // No generation yet: the first check authenticates again, so a reload
  // between the call's own check and this line is not missed.
  uint64_t tokens_seen = kNoTokenGeneration;
  v1::UploadDatasetRequest* message = nullptr;
  CRIRL_ASSIGN_OR_RETURN(bool more, ReadUploadMessage(reader, 0, &arena, &message));
  if (!more) {
    if (context->IsCancelled()) return InterruptedStatus(context, "before the header arrived");
    return absl::InvalidArgumentError("header: the first message must carry the header");
  }
  if (!message->has_header()) {
    return absl::InvalidArgumentError("header: the first message must carry the header");
  }
  UploadIntegrity integrity;
  CRIRL_RETURN_IF_ERROR(integrity.Announce("header", message->header().expected_sha256(),
                                           message->header().has_expected_num_steps(),
                                           message->header().expected_num_steps()));
  CRIRL_ASSIGN_OR_RETURN(convert::DatasetBuilder builder,
                         convert::DatasetBuilder::Create(message->header()));
  auto CheckDatasetSize = [&](const convert::DatasetBuilder& b) -> absl::Status {
    if (b.size_bytes() <= options_.max_dataset_bytes) return absl::OkStatus();
    return absl::ResourceExhaustedError(absl::StrCat(
        "dataset exceeds the server's limit of ", options_.max_dataset_bytes, " bytes (",
        b.size_bytes(), " bytes after ", b.num_steps(),
        " steps); upload less data or raise the server's --max-dataset-mb"));
  };
  std::string flat;  // a chunk that arrived in several slices
  int64_t index = 0;
  int64_t trailer_index = 0;  // the trailer's message index, 0 before it
  while (true) {
    arena.Reset();
    CRIRL_ASSIGN_OR_RETURN(more, ReadUploadMessage(reader, index + 1, &arena, &message,
                                                   trailer_index > 0 ? nullptr : &builder,
                                                   &flat));
    if (!more) break;
    ++index;
    CRIRL_RETURN_IF_ERROR(StillAuthenticated(options_.auth, *context, &tokens_seen));
    if (message == nullptr) {  // a chunk the builder took as bytes
      CRIRL_RETURN_IF_ERROR(CheckDatasetSize(builder));
      continue;
    }
    if (trailer_index > 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "trailer: message ", index, " follows the trailer (message ", trailer_index,
          "); the trailer must be the last message; nothing was stored"));
    }
    if (message->has_header()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "header: message ", index, " carries a header; only the first message may"));
    }
    if (message->has_trailer()) {
      trailer_index = index;
      CRIRL_RETURN_IF_ERROR(integrity.Announce("trailer", message->trailer().expected_sha256(),
                                               message->trailer().has_expected_num_steps(),
                                               message->trailer().expected_num_steps()));
      continue;
    }
    if (!message->has_chunk()) continue;  // an empty message adds nothing
    CRIRL_RETURN_IF_ERROR(builder.Add(message->chunk()));
    CRIRL_RETURN_IF_ERROR(CheckDatasetSize(builder));
  }
  arena.Reset();
  // Read() also ends when the client cancels or the deadline passes: an
  // incomplete stream must not be stored as a (smaller) dataset.
  if (context->IsCancelled()) return InterruptedStatus(context, "during the upload");
  if (integrity.check_steps && builder.num_steps() != integrity.steps) {
    return absl::DataLossError(absl::StrCat(
        integrity.steps_field, ".expected_num_steps: the client announced ", integrity.steps,
        " steps but the server received ", builder.num_steps(), "; nothing was stored"));
  }

  v1::DatasetInfo info;
  CRIRL_ASSIGN_OR_RETURN(const convert::MappedBytes content, builder.FinishBytes(&info));
  *dataset_id = info.dataset_id();
  if (!integrity.sha256.empty() && integrity.sha256 != info.dataset_id()) {
    return absl::DataLossError(absl::StrCat(
        integrity.sha256_field, ".expected_sha256: the client announced ", integrity.sha256,
        " but the received content hashes to ", info.dataset_id(), "; nothing was stored"));
  }
  info.set_tenant(who.tenant);
  if (!info.has_create_time()) {
    *info.mutable_create_time() = google::protobuf::util::TimeUtil::GetCurrentTime();
  }
  CRIRL_ASSIGN_OR_RETURN(const bool created, store_->PutSerializedDataset(info, content.view()));
  if (!created) {
    // Report the stored dataset (its original create_time).
    CRIRL_ASSIGN_OR_RETURN(info,
                           store_->GetDatasetInfo(jobs::Scope::Tenant(who.tenant),
                                                  info.dataset_id()));
  }
  if (options_.metrics != nullptr) options_.metrics->Upload(info.size_bytes(), info.num_steps());
  *response->mutable_dataset() = std::move(info);
  response->set_created(created);
  return absl::OkStatus();
}

grpc::Status CrIrlServiceImpl::GetDataset(grpc::ServerContext* context,
                                          const v1::GetDatasetRequest* request,
                                          v1::DatasetInfo* response) {
  return Handle("GetDataset", *context, "dataset", request->dataset_id(),
                [&](const Principal& who) -> absl::Status {
                  CRIRL_RETURN_IF_ERROR(RequireId("dataset_id", request->dataset_id()));
                  CRIRL_ASSIGN_OR_RETURN(
                      *response, store_->GetDatasetInfo(who.scope(), request->dataset_id()));
                  return absl::OkStatus();
                });
}

grpc::Status CrIrlServiceImpl::ListDatasets(grpc::ServerContext* context,
                                            const v1::ListDatasetsRequest* request,
                                            v1::ListDatasetsResponse* response) {
  return Handle("ListDatasets", *context, nullptr, {}, [&](const Principal& who) -> absl::Status {
    return DoListDatasets(who, *request, response);
  });
}

absl::Status CrIrlServiceImpl::DoListDatasets(const Principal& who,
                                              const v1::ListDatasetsRequest& request,
                                              v1::ListDatasetsResponse* response) {
  CRIRL_ASSIGN_OR_RETURN(const int32_t page_size, PageSize(request.page_size()));
  // The cursor is (id, tenant): one content can be held by several tenants.
  // A token without a tenant (from an older server) resumes after every
  // copy of its id, as it did.
  auto fetch = [&](const std::string& after, int32_t limit) {
    const size_t split = after.find('\n');
    const std::string after_id = after.substr(0, split);
    const std::string after_tenant =
        split == std::string::npos ? (after.empty() ? "" : "\x7f") : after.substr(split + 1);
    return store_->ListDatasets(who.scope(), after_id, after_tenant, limit);
  };
  auto cursor_of = [](const v1::DatasetInfo& last) {
    return absl::StrCat(last.dataset_id(), "\n", last.tenant());
  };
  return ListPage("datasets", page_size, request.page_token(), fetch, cursor_of,
                  response->mutable_datasets(), response->mutable_next_page_token());
}

grpc::Status CrIrlServiceImpl::DeleteDataset(grpc::ServerContext* context,
                                             const v1::DeleteDatasetRequest* request,
                                             v1::DeleteDatasetResponse* response) {
  return Handle("DeleteDataset", *context, "dataset", request->dataset_id(),
                [&](const Principal& who) -> absl::Status {
                  CRIRL_RETURN_IF_ERROR(RequireId("dataset_id", request->dataset_id()));
                  // The store refuses (FAILED_PRECONDITION) while queued or running jobs
                  // use the dataset, inside the same transaction as the delete.
                  return store_->DeleteDataset(who.scope(), request->dataset_id());
                });
}

// ------------------------------------------------------------------ jobs

// The job memory estimate (server/jobs/job_memory.cc) assumes the core's
// dense sample limit and V-estimate neighbours: a spec may lower them, not
// raise them past what the estimate bounded.
static absl::Status CheckSpecLimits(const v1::JobSpec& spec) {
  const ContinuousCrIrlOptions defaults;
  if (spec.has_max_samples() && spec.max_samples() > defaults.max_samples) {
    return absl::ResourceExhaustedError(
        absl::StrCat("spec.max_samples: ", spec.max_samples(), " is above this server's limit ",
                     defaults.max_samples, " (the dense solver is O(n^3))"));
  }
  if (spec.has_value_neighbors() && spec.value_neighbors() > defaults.value_neighbors) {
    return absl::ResourceExhaustedError(
        absl::StrCat("spec.value_neighbors: ", spec.value_neighbors(),
                     " is above this server's limit ", defaults.value_neighbors));
  }
  return absl::OkStatus();
}

grpc::Status CrIrlServiceImpl::SubmitJob(grpc::ServerContext* context,
                                         const v1::SubmitJobRequest* request,
                                         v1::Job* response) {
  return Handle(
      "SubmitJob", *context, "dataset", request->spec().dataset_id(),
      [&](const Principal& who, RpcLog& log) -> absl::Status {
        if (!request->spec().dataset_id().empty()) {
          CRIRL_RETURN_IF_ERROR(RequireId("spec.dataset_id", request->spec().dataset_id()));
        }
        CRIRL_RETURN_IF_ERROR(CheckSpecLimits(request->spec()));
        // The manager validates the spec (naming the field), its memory
        // estimate, the request_id and the queue limit.
        CRIRL_ASSIGN_OR_RETURN(
            *response, manager_->Submit(who.scope(), request->spec(), request->request_id()));
        log.SetId("job", response->job_id());
        return absl::OkStatus();
      });
}

grpc::Status CrIrlServiceImpl::GetJob(grpc::ServerContext* context,
                                      const v1::GetJobRequest* request, v1::Job* response) {
  return Handle("GetJob", *context, "job", request->job_id(),
                [&](const Principal& who) -> absl::Status {
                  CRIRL_RETURN_IF_ERROR(RequireId("job_id", request->job_id()));
                  CRIRL_ASSIGN_OR_RETURN(*response, manager_->Get(who.scope(), request->job_id()));
                  return absl::OkStatus();
                });
}

grpc::Status CrIrlServiceImpl::ListJobs(grpc::ServerContext* context,
                                        const v1::ListJobsRequest* request,
                                        v1::ListJobsResponse* response) {
  return Handle("ListJobs", *context, nullptr, {}, [&](const Principal& who) -> absl::Status {
    return DoListJobs(who, *request, response);
  });
}

absl::Status CrIrlServiceImpl::DoListJobs(const Principal& who, const v1::ListJobsRequest& request,
                                          v1::ListJobsResponse* response) {
  if (!v1::JobState_IsValid(request.state())) {
    return absl::InvalidArgumentError(
        absl::StrCat("state: ", static_cast<int>(request.state()), " is not a JobState"));
  }
  if (!request.dataset_id().empty()) {
    CRIRL_RETURN_IF_ERROR(RequireId("dataset_id", request.dataset_id()));
  }
  CRIRL_ASSIGN_OR_RETURN(const int32_t page_size, PageSize(request.page_size()));
  auto fetch = [&](const std::string& after, int32_t limit) {
    return store_->ListJobs(who.scope(), request.state(), request.dataset_id(), after, limit);
  };
  return ListPage("jobs", page_size, request.page_token(), fetch,
                  [](const v1::Job& last) { return last.job_id(); }, response->mutable_jobs(),
                  response->mutable_next_page_token());
}

grpc::Status CrIrlServiceImpl::CancelJob(grpc::ServerContext* context,
                                         const v1::CancelJobRequest* request,
                                         v1::Job* response) {
  return Handle(
      "CancelJob", *context, "job", request->job_id(), [&](const Principal& who) -> absl::Status {
        CRIRL_RETURN_IF_ERROR(RequireId("job_id", request->job_id()));
        CRIRL_ASSIGN_OR_RETURN(*response, manager_->Cancel(who.scope(), request->job_id()));
        return absl::OkStatus();
      });
}

grpc::Status CrIrlServiceImpl::DeleteJob(grpc::ServerContext* context,
                                         const v1::DeleteJobRequest* request,
                                         v1::DeleteJobResponse* response) {
  return Handle("DeleteJob", *context, "job", request->job_id(),
                [&](const Principal& who) -> absl::Status {
                  CRIRL_RETURN_IF_ERROR(RequireId("job_id", request->job_id()));
                  return manager_->Delete(who.scope(), request->job_id());
                });
}

grpc::Status CrIrlServiceImpl::WatchJob(grpc::ServerContext* context,
                                        const v1::WatchJobRequest* request,
                                        grpc::ServerWriter<v1::JobEvent>* writer) {
  return Handle("WatchJob", *context, "job", request->job_id(),
                [&](const Principal& who) -> absl::Status {
                  return DoWatch(who, context, *request, writer);
                });
}

absl::Status CrIrlServiceImpl::DoWatch(const Principal& who, grpc::ServerContext* context,
                                       const v1::WatchJobRequest& request,
                                       grpc::ServerWriter<v1::JobEvent>* writer) {
  CRIRL_RETURN_IF_ERROR(RequireId("job_id", request.job_id()));
  if (request.after_sequence() < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("after_sequence: ", request.after_sequence(), " is negative"));
  }
  CRIRL_ASSIGN_OR_RETURN(const StreamLimits::Slot slot, watch_streams_.Acquire(who.tenant));
  bool write_failed = false;
  int64_t last_sequence = request.after_sequence();
  // Polled with the cancellation (every 100 ms): a token removed from the
  // file by a reload ends the stream.
  // No generation yet: the first check authenticates again, so a reload
  // between the call's own check and this line is not missed.
  uint64_t tokens_seen = kNoTokenGeneration;
  absl::Status revoked;
  const absl::Status status = manager_->Watch(
      who.scope(), request.job_id(), request.after_sequence(),
      [&](const v1::JobEvent& event) {
        if (!writer->Write(event)) write_failed = true;
        if (!write_failed) last_sequence = event.sequence();
        return !write_failed;
      },
      // The caller's deadline and cancellation reach the domain here.
      [&] {
        if (revoked.ok()) revoked = StillAuthenticated(options_.auth, *context, &tokens_seen);
        return !revoked.ok() || context->IsCancelled() || PastDeadline(context) ||
               shutting_down_.load();
      });
  if (!revoked.ok()) return revoked;
  if (absl::IsCancelled(status) && shutting_down_.load() && !context->IsCancelled() &&
      !PastDeadline(context)) {
    return absl::UnavailableError(absl::StrCat(
        "the server is shutting down; the job resumes after the restart (watch again with "
        "after_sequence = ", last_sequence, ")"));
  }
  if (!status.ok()) return status;
  if (write_failed || context->IsCancelled() || PastDeadline(context)) {
    return InterruptedStatus(context, "while watching the job");
  }
  return absl::OkStatus();
}

// ------------------------------------------------------------------ results

absl::StatusOr<v1::store::StoredResult> CrIrlServiceImpl::SucceededResult(
    const Principal& who, const std::string& job_id) {
  CRIRL_RETURN_IF_ERROR(RequireId("job_id", job_id));
  CRIRL_ASSIGN_OR_RETURN(const v1::Job job, manager_->Get(who.scope(), job_id));
  switch (job.state()) {
    case v1::JOB_STATE_SUCCEEDED:
      return store_->GetResult(job_id);
    case v1::JOB_STATE_FAILED:
      return absl::FailedPreconditionError(absl::StrCat(
          "job ", job_id, " FAILED (", absl::StatusCodeToString(
                                            static_cast<absl::StatusCode>(job.error().code())),
          ": ", job.error().message(), "); it has no result"));
    case v1::JOB_STATE_CANCELLED:
      return absl::FailedPreconditionError(
          absl::StrCat("job ", job_id, " was CANCELLED; it has no result"));
    default:
      return absl::FailedPreconditionError(
          absl::StrCat("job ", job_id, " is ", convert::JobStateName(job.state()),
                       "; its result exists once it has SUCCEEDED (watch it until it finishes)"));
  }
}

grpc::Status CrIrlServiceImpl::GetResult(grpc::ServerContext* context,
                                         const v1::GetResultRequest* request,
                                         grpc::ServerWriter<v1::ResultChunk>* writer) {
  return Handle("GetResult", *context, "job", request->job_id(),
                [&](const Principal& who) -> absl::Status {
                  return DoGetResult(who, context, *request, writer);
                });
}

absl::Status CrIrlServiceImpl::DoGetResult(const Principal& who, grpc::ServerContext* context,
                                           const v1::GetResultRequest& request,
                                           grpc::ServerWriter<v1::ResultChunk>* writer) {
  if (request.rows_per_chunk() < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("rows_per_chunk: ", request.rows_per_chunk(), " is negative"));
  }
  CRIRL_ASSIGN_OR_RETURN(v1::store::StoredResult result, SucceededResult(who, request.job_id()));

  const int32_t num_actions = std::max(1, result.header().num_actions());
  const int64_t row_cap = std::max<int64_t>(1, kMaxResultChunkBytes / (8 * int64_t{num_actions} + 8));
  const int32_t rows_per_chunk = static_cast<int32_t>(std::min<int64_t>(
      request.rows_per_chunk() == 0 ? kDefaultRowsPerChunk : request.rows_per_chunk(), row_cap));

  v1::ResultChunk chunk;
  *chunk.mutable_header() = std::move(*result.mutable_header());
  chunk.mutable_header()->set_job_id(request.job_id());
  if (!writer->Write(chunk)) return InterruptedStatus(context, "while sending the result");
  const int32_t num_rows = result.table_size();
  for (int32_t first = 0; first < num_rows; first += rows_per_chunk) {
    chunk.Clear();
    v1::RewardTableRows* rows = chunk.mutable_table_rows();
    rows->set_first_state(first);
    const int32_t end = std::min(num_rows, first + rows_per_chunk);
    for (int32_t s = first; s < end; ++s) *rows->add_rows() = std::move(*result.mutable_table(s));
    if (!writer->Write(chunk)) return InterruptedStatus(context, "while sending the result");
  }
  return absl::OkStatus();
}

grpc::Status CrIrlServiceImpl::EvaluateReward(grpc::ServerContext* context,
                                              const v1::EvaluateRewardRequest* request,
                                              v1::EvaluateRewardResponse* response) {
  return Handle(
      "EvaluateReward", *context, "job", request->job_id(),
      [&](const Principal& who) -> absl::Status { return DoEvaluate(who, *request, response); });
}

absl::Status CrIrlServiceImpl::DoEvaluate(const Principal& who,
                                          const v1::EvaluateRewardRequest& request,
                                          v1::EvaluateRewardResponse* response) {
  CRIRL_ASSIGN_OR_RETURN(const v1::store::StoredResult result,
                         SucceededResult(who, request.job_id()));
  CRIRL_ASSIGN_OR_RETURN(const Vector rewards,
                         evaluator_.Evaluate(request.job_id(), result, request));
  response->mutable_rewards()->Reserve(static_cast<int>(rewards.size()));
  for (Eigen::Index i = 0; i < rewards.size(); ++i) response->add_rewards(rewards(i));
  CRIRL_ASSIGN_OR_RETURN(const std::optional<RewardInterval> interval,
                         evaluator_.EvaluateInterval(request.job_id(), result, request));
  if (interval.has_value()) {
    for (Eigen::Index i = 0; i < interval->lower.size(); ++i) {
      response->add_lower(interval->lower(i));
      response->add_upper(interval->upper(i));
    }
  }
  return absl::OkStatus();
}

}  // namespace crirl::service
