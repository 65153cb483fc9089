// gRPC handlers of crirl.v1.CrIrl over the job layer. Handlers are thin: map
// the call's deadline and cancellation into the domain, call JobStore /
// JobManager / proto conversion, convert the status once
// (status_convert.h), and write one log line per RPC (method, status code,
// latency, tenant, job or dataset id; client strings capped and escaped).
// Every handler first authenticates the caller (auth.h) and works in its
// tenant's scope; an exception in a handler becomes a typed status
// (RESOURCE_EXHAUSTED for allocation failures), never gRPC's UNKNOWN.
#ifndef CRIRL_SERVER_SERVICE_CRIRL_SERVICE_H_
#define CRIRL_SERVER_SERVICE_CRIRL_SERVICE_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "crirl/v1/crirl.grpc.pb.h"
#include "server/jobs/job_manager.h"
#include "server/jobs/job_store.h"
#include "server/jobs/reward_evaluator.h"
#include "server/service/service_metrics.h"
#include "server/service/auth.h"
#include "server/service/stream_limits.h"

namespace crirl::service {

struct ServiceOptions {
  // Largest canonical dataset an upload may build (RESOURCE_EXHAUSTED beyond).
  int64_t max_dataset_bytes = int64_t{256} << 20;
  // Largest message the server accepts (gRPC receive limit, applied by
  // ConfigureServerBuilder).
  int64_t max_message_bytes = int64_t{16} << 20;
  // List calls: page_size 0 means default_page_size; larger than
  // max_page_size is clamped.
  int32_t default_page_size = 50;
  int32_t max_page_size = 1000;
  // Borrowed, may be null: receives one call per RPC and per upload.
  ServiceMetrics* metrics = nullptr;
  // Bearer tokens (borrowed, may be null: no authentication, one tenant "").
  const TokenAuthenticator* auth = nullptr;
  // Per tenant, at most this many open WatchJob streams and uploads in
  // progress (RESOURCE_EXHAUSTED beyond; 0 = no cap).
  int32_t max_watch_streams_per_tenant = 64;
  int32_t max_uploads_per_tenant = 8;
  // All sizes > 0, default_page_size <= max_page_size, max_message_bytes
  // fits gRPC's int limit.
  absl::Status Validate() const;
};

// Applies the transport side of `options` (receive message limit) to a
// builder.
void ConfigureServerBuilder(const ServiceOptions& options, grpc::ServerBuilder* builder);

class CrIrlServiceImpl final : public v1::CrIrl::Service {
 public:
  // Borrows `store` and `manager` (must outlive the service). `options`
  // must pass Validate().
  CrIrlServiceImpl(jobs::JobStore* store, jobs::JobManager* manager,
                   const ServiceOptions& options);

  // Makes open WatchJob streams end promptly with UNAVAILABLE (watch again
  // after the restart) instead of holding a graceful server Shutdown until
  // its deadline. Call before grpc::Server::Shutdown.
  void BeginShutdown();

  // Replaced by UploadDatasetRaw in the constructor (it parses messages
  // itself, so an unparseable one fails the upload instead of ending it).
  grpc::Status UploadDataset(grpc::ServerContext* context,
                             grpc::ServerReader<v1::UploadDatasetRequest>* reader,
                             v1::UploadDatasetResponse* response) override;
  grpc::Status UploadDatasetRaw(grpc::ServerContext* context,
                                grpc::ServerReader<grpc::ByteBuffer>* reader,
                                grpc::ByteBuffer* response);
  grpc::Status GetDataset(grpc::ServerContext* context, const v1::GetDatasetRequest* request,
                          v1::DatasetInfo* response) override;
  grpc::Status ListDatasets(grpc::ServerContext* context,
                            const v1::ListDatasetsRequest* request,
                            v1::ListDatasetsResponse* response) override;
  grpc::Status DeleteDataset(grpc::ServerContext* context,
                             const v1::DeleteDatasetRequest* request,
                             v1::DeleteDatasetResponse* response) override;

  grpc::Status SubmitJob(grpc::ServerContext* context, const v1::SubmitJobRequest* request,
                         v1::Job* response) override;
  grpc::Status GetJob(grpc::ServerContext* context, const v1::GetJobRequest* request,
                      v1::Job* response) override;
  grpc::Status ListJobs(grpc::ServerContext* context, const v1::ListJobsRequest* request,
                        v1::ListJobsResponse* response) override;
  grpc::Status CancelJob(grpc::ServerContext* context, const v1::CancelJobRequest* request,
                         v1::Job* response) override;
  grpc::Status DeleteJob(grpc::ServerContext* context, const v1::DeleteJobRequest* request,
                         v1::DeleteJobResponse* response) override;
  grpc::Status WatchJob(grpc::ServerContext* context, const v1::WatchJobRequest* request,
                        grpc::ServerWriter<v1::JobEvent>* writer) override;

  grpc::Status GetResult(grpc::ServerContext* context, const v1::GetResultRequest* request,
                         grpc::ServerWriter<v1::ResultChunk>* writer) override;
  grpc::Status EvaluateReward(grpc::ServerContext* context,
                              const v1::EvaluateRewardRequest* request,
                              v1::EvaluateRewardResponse* response) override;

 private:
  // The authenticated caller; `set_tenant` receives its tenant for the log.
  using RpcLogTenant = std::function<void(const std::string&)>;
  absl::StatusOr<Principal> Caller(const grpc::ServerContext& context,
                                   RpcLogTenant set_tenant) const;
  // One RPC as the handlers run it: one log line and the metrics for
  // `method` (naming the resource `id_kind`=`id` unless `id_kind` is null),
  // the caller authenticated, then `body(who)` with exceptions turned into
  // statuses; the status is converted once. A body taking (who, log) may name
  // the resource it creates with log.SetId.
  template <typename Body>
  grpc::Status Handle(const char* method, const grpc::ServerContext& context,
                      const char* id_kind, const std::string& id, Body body);
  // The domain side of each RPC: plain absl::Status, no gRPC status.
  absl::Status DoUpload(const Principal& who, grpc::ServerContext* context,
                        grpc::ServerReader<grpc::ByteBuffer>* reader,
                        v1::UploadDatasetResponse* response, std::string* dataset_id);
  absl::Status DoListDatasets(const Principal& who, const v1::ListDatasetsRequest& request,
                              v1::ListDatasetsResponse* response);
  absl::Status DoListJobs(const Principal& who, const v1::ListJobsRequest& request,
                          v1::ListJobsResponse* response);
  absl::Status DoWatch(const Principal& who, grpc::ServerContext* context,
                       const v1::WatchJobRequest& request,
                       grpc::ServerWriter<v1::JobEvent>* writer);
  absl::Status DoGetResult(const Principal& who, grpc::ServerContext* context,
                           const v1::GetResultRequest& request,
                           grpc::ServerWriter<v1::ResultChunk>* writer);
  absl::Status DoEvaluate(const Principal& who, const v1::EvaluateRewardRequest& request,
                          v1::EvaluateRewardResponse* response);
  // The stored result of a SUCCEEDED job; FailedPrecondition otherwise.
  absl::StatusOr<v1::store::StoredResult> SucceededResult(const Principal& who,
                                                          const std::string& job_id);
  absl::StatusOr<int32_t> PageSize(int32_t requested) const;

  jobs::JobStore* const store_;
  jobs::JobManager* const manager_;
  const ServiceOptions options_;
  jobs::RewardEvaluator evaluator_;
  StreamLimits watch_streams_;
  StreamLimits uploads_;
  std::atomic<bool> shutting_down_{false};
};

}  // namespace crirl::service

#endif  // CRIRL_SERVER_SERVICE_CRIRL_SERVICE_H_
