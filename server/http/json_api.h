// The JSON API of the web view, /api/v1/...: each route makes the gRPC
// call of the same name on the server's in-process channel, forwarding the
// request's `Authorization: Bearer TOKEN` as the gRPC clients' metadata, so
// authentication, tenants, validation, limits, interceptors, logs and
// metrics are the gRPC ones. Messages are converted with protobuf's
// standard JSON mapping (json_util); query parameters are the request
// message's fields (?state=SUCCEEDED&page_size=20 is ListJobsRequest
// {state: JOB_STATE_SUCCEEDED, page_size: 20}); a gRPC status becomes an
// HTTP status and {"code", "message"} (http_response.h). Routes, all GET
// (docs/api.md, "HTTP API"):
//
//   /api/v1/datasets                 ListDatasets   (page_size, page_token)
//   /api/v1/datasets/ID              GetDataset
//   /api/v1/jobs                     ListJobs       (state, dataset_id, page_size, page_token)
//   /api/v1/jobs/ID                  GetJob
//   /api/v1/jobs/ID/events           WatchJob       (after_sequence; wait_ms: a long poll)
//   /api/v1/jobs/ID/result           GetResult      (part=summary | table | model | document)
//   /api/v1/jobs/ID/reward.svg       GetResult, drawn (x, y, resolution)
//   /api/v1/jobs/ID/diagnostics.svg  GetResult, drawn
//   /api/v1/jobs/ID/command          GetJob -> the `crirl submit` line
#ifndef CRIRL_SERVER_HTTP_JSON_API_H_
#define CRIRL_SERVER_HTTP_JSON_API_H_

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "crirl/v1/crirl.grpc.pb.h"
#include "server/http/http_response.h"

namespace crirl::http {

class JsonApi {
 public:
  // `channel`: the gRPC server's in-process channel (shared);
  // `grpc_address`: the gRPC listener, for the reproduce command's --server.
  JsonApi(std::shared_ptr<grpc::Channel> channel, std::string grpc_address);

  // One request under /api/ (thread-safe: the stub is).
  HttpResponse Handle(const HttpRequest& request) const;

 private:
  std::unique_ptr<v1::CrIrl::Stub> stub_;
  const std::string grpc_address_;
};

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_JSON_API_H_
