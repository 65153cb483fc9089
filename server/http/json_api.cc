#include "server/http/json_api.h"

#include <algorithm>
#include <chrono>
#include <sstream>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/formats/csv.h"
#include "core/formats/reward_model_json.h"
#include "proto/convert/result_document.h"
#include "proto/convert/stored_result.h"
#include "server/http/http_response.h"
#include "server/http/reproduce_command.h"
#include "server/http/reward_svg.h"

namespace crirl::http {
namespace {

using grpc::StatusCode;

// One unary call's time limit: the API answers from the store.
constexpr auto kCallTimeout = std::chrono::seconds(30);
// Events: how long a long poll may wait for new events.
// (A shutdown waits for a poll in flight: kept short.)
constexpr int64_t kDefaultWaitMs = 0, kMaxWaitMs = 5000;

struct Query {
  std::vector<std::pair<std::string, std::string>> params;
  // The value of `name` ("" when absent); removes it from `params`.
  std::string Take(const std::string& name) {
    std::string value;
    for (auto it = params.begin(); it != params.end();) {
      if (it->first == name) {
        value = it->second;
        it = params.erase(it);
      } else {
        ++it;
      }
    }
    return value;
  }
};

// The query's parameters as the request message's fields, through the JSON
// mapping (so a bad value or an unknown name is refused as JSON would be):
// "state" accepts SUCCEEDED for JOB_STATE_SUCCEEDED.
grpc::Status QueryToMessage(const Query& query, google::protobuf::Message* message) {
  nlohmann::json object = nlohmann::json::object();
  for (const auto& [name, value] : query.params) {
    if (object.contains(name)) {
      return grpc::Status(StatusCode::INVALID_ARGUMENT,
                          absl::StrCat("query: ", name, " is given twice"));
    }
    std::string v = value;
    if (name == "state" && !v.empty() && !absl::StartsWith(absl::AsciiStrToUpper(v), "JOB_STATE_")) {
      v = absl::StrCat("JOB_STATE_", absl::AsciiStrToUpper(v));
    }
    object[name] = v;
  }
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const auto status = google::protobuf::util::JsonStringToMessage(
      object.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), message, options);
  if (!status.ok()) {
    return grpc::Status(StatusCode::INVALID_ARGUMENT,
                        absl::StrCat("query: ", std::string(status.message())));
  }
  return grpc::Status::OK;
}

std::string ToJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  std::string out;
  // Serialising a valid message cannot fail.
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  return out;
}

// A client context carrying the caller's token, as the gRPC clients send
// it (the token is only forwarded, never logged).
void Prepare(const HttpRequest& req, grpc::ClientContext* context,
             std::chrono::system_clock::duration timeout = kCallTimeout) {
  if (!req.authorization.empty()) context->AddMetadata("authorization", req.authorization);
  context->set_deadline(std::chrono::system_clock::now() + timeout);
}

struct FetchedResult {
  v1::ResultHeader header;
  Matrix table;
  std::vector<v1::RewardTableRows> rows;
};

grpc::Status FetchResult(v1::CrIrl::Stub* stub, const HttpRequest& req, const std::string& job_id,
                         FetchedResult* out) {
  grpc::ClientContext context;
  Prepare(req, &context);
  v1::GetResultRequest request;
  request.set_job_id(job_id);
  std::unique_ptr<grpc::ClientReader<v1::ResultChunk>> reader = stub->GetResult(&context, request);
  v1::ResultChunk chunk;
  bool have_header = false;
  while (reader->Read(&chunk)) {
    if (chunk.has_header()) {
      out->header = std::move(*chunk.mutable_header());
      out->table = Matrix::Zero(out->header.num_states(), out->header.num_actions());
      have_header = true;
    } else if (chunk.has_table_rows() && have_header) {
      const v1::RewardTableRows& rows = chunk.table_rows();
      for (int i = 0; i < rows.rows_size(); ++i) {
        const int s = rows.first_state() + i;
        if (s < 0 || s >= out->table.rows()) continue;
        const auto& values = rows.rows(i).values();
        for (int a = 0; a < values.size() && a < out->table.cols(); ++a) out->table(s, a) = values[a];
      }
      out->rows.push_back(std::move(*chunk.mutable_table_rows()));
    }
  }
  grpc::Status status = reader->Finish();
  if (status.ok() && !have_header) {
    return grpc::Status(StatusCode::INTERNAL, "the result stream had no header");
  }
  return status;
}

template <typename Request, typename Response, typename Method>
HttpResponse Unary(const HttpRequest& req, v1::CrIrl::Stub* stub, Method method,
                   const Request& request) {
  grpc::ClientContext context;
  Prepare(req, &context);
  Response response;
  const grpc::Status status = (stub->*method)(&context, request, &response);
  if (!status.ok()) return Error(status);
  return Json(ToJson(response));
}

HttpResponse Events(const HttpRequest& req, v1::CrIrl::Stub* stub, const std::string& job_id,
                   Query query) {
  int64_t wait_ms = kDefaultWaitMs;
  if (const std::string w = query.Take("wait_ms"); !w.empty()) {
    if (!absl::SimpleAtoi(w, &wait_ms) || wait_ms < 0 || wait_ms > kMaxWaitMs) {
      return Error(StatusCode::INVALID_ARGUMENT,
                       absl::StrCat("wait_ms: \"", w, "\" is not an integer in [0, ", kMaxWaitMs,
                                    "]"));
    }
  }
  v1::WatchJobRequest request;
  if (grpc::Status st = QueryToMessage(query, &request); !st.ok()) return Error(st);
  request.set_job_id(job_id);
  // The stored events come at once; a live job's stream stays open, so it is
  // bounded by the wait (at least long enough to read the stored events).
  grpc::ClientContext context;
  Prepare(req, &context, std::chrono::milliseconds(std::max<int64_t>(wait_ms, 300)));
  std::unique_ptr<grpc::ClientReader<v1::JobEvent>> reader = stub->WatchJob(&context, request);
  std::vector<std::string> events;
  v1::JobEvent event;
  while (reader->Read(&event)) {
    events.push_back(ToJson(event));
  }
  const grpc::Status status = reader->Finish();
  const bool finished = status.ok();
  // The poll's own deadline ended the stream: the client sees
  // DEADLINE_EXCEEDED, or CANCELLED when the service noticed the cancelled
  // call before its deadline check (nothing else cancels this call).
  const bool interrupted = status.error_code() == StatusCode::DEADLINE_EXCEEDED ||
                           status.error_code() == StatusCode::CANCELLED;
  if (!finished && !interrupted) return Error(status);
  std::string body = "{\"events\":[";
  for (size_t i = 0; i < events.size(); ++i) absl::StrAppend(&body, i ? "," : "", events[i]);
  absl::StrAppend(&body, "],\"finished\":", finished ? "true" : "false", "}");
  return Json(body);
}

HttpResponse Result(const HttpRequest& req, v1::CrIrl::Stub* stub, const std::string& job_id,
                   Query query) {
  const std::string part = query.Take("part");
  if (!query.params.empty()) {
    return Error(StatusCode::INVALID_ARGUMENT,
                     absl::StrCat("query: unknown parameter ", query.params.front().first));
  }
  if (!part.empty() && part != "summary" && part != "table" && part != "model" &&
      part != "document") {
    return Error(StatusCode::INVALID_ARGUMENT,
                     absl::StrCat("part: \"", part,
                                  "\" is not summary, table, model or document"));
  }
  FetchedResult r;
  if (grpc::Status st = FetchResult(stub, req, job_id, &r); !st.ok()) return Error(st);
  if (part.empty()) {
    std::string body = absl::StrCat("{\"header\":", ToJson(r.header), ",\"tableRows\":[");
    for (size_t i = 0; i < r.rows.size(); ++i) absl::StrAppend(&body, i ? "," : "", ToJson(r.rows[i]));
    absl::StrAppend(&body, "]}");
    return Json(body);
  }
  if (part == "summary") return Json(ToJson(r.header));
  if (part == "document") {
    absl::StatusOr<nlohmann::json> doc = convert::ResultDocumentJson(job_id, r.header, r.table);
    if (!doc.ok()) return Error(StatusCode::INTERNAL, std::string(doc.status().message()));
    return Attachment("application/json; charset=utf-8", doc->dump(2) + "\n", "result.json");
  }
  if (part == "table") {
    if (r.header.has_continuous_model()) {
      return Error(StatusCode::FAILED_PRECONDITION,
                       "the job's result has no reward table (continuous domain): part=model");
    }
    std::ostringstream csv;
    if (absl::Status st = formats::WriteRewardTable(r.table, csv); !st.ok()) {
      return Error(StatusCode::INTERNAL, std::string(st.message()));
    }
    return Attachment("text/csv; charset=utf-8", csv.str(), "reward_table.csv");
  }
  // part == "model"
  if (!r.header.has_continuous_model()) {
    return Error(StatusCode::FAILED_PRECONDITION,
                     "the job's result has no kNN reward model (finite domain): part=table");
  }
  absl::StatusOr<KnnRewardModel> model = convert::ToKnnRewardModel(r.header.continuous_model());
  if (!model.ok()) return Error(StatusCode::INTERNAL, std::string(model.status().message()));
  return Attachment("application/json; charset=utf-8",
                    formats::RewardModelToJson(*model).dump(2) + "\n", "reward_model.json");
}

HttpResponse Svg(const HttpRequest& req, v1::CrIrl::Stub* stub, const std::string& job_id,
                 Query query, bool reward) {
  RewardSvgRequest request;
  if (reward) {
    if (std::string x = query.Take("x"); !x.empty()) request.x = std::move(x);
    if (std::string y = query.Take("y"); !y.empty()) request.y = std::move(y);
    if (const std::string n = query.Take("resolution"); !n.empty()) {
      if (!absl::SimpleAtoi(n, &request.resolution)) {
        return Error(StatusCode::INVALID_ARGUMENT,
                         absl::StrCat("resolution: \"", n, "\" is not an integer"));
      }
    }
    if (const std::string w = query.Take("width"); !w.empty()) {
      if (w != "0" && w != "1") {
        return Error(StatusCode::INVALID_ARGUMENT,
                     absl::StrCat("width: \"", w, "\" is not 0 or 1"));
      }
      request.interval_width = w == "1";
    }
  }
  if (!query.params.empty()) {
    return Error(StatusCode::INVALID_ARGUMENT,
                     absl::StrCat("query: unknown parameter ", query.params.front().first));
  }
  FetchedResult r;
  if (grpc::Status st = FetchResult(stub, req, job_id, &r); !st.ok()) return Error(st);
  absl::StatusOr<std::string> svg =
      reward ? RewardSvg(r.header, r.table, request) : DiagnosticsSvg(r.header);
  if (!svg.ok()) {
    return Error(static_cast<StatusCode>(svg.status().code()),
                     std::string(svg.status().message()));
  }
  return Body(200, "image/svg+xml", *std::move(svg));
}

HttpResponse Command(const HttpRequest& req, v1::CrIrl::Stub* stub, const std::string& job_id,
                     const std::string& grpc_address) {
  grpc::ClientContext context;
  Prepare(req, &context);
  v1::GetJobRequest request;
  request.set_job_id(job_id);
  v1::Job job;
  if (grpc::Status st = stub->GetJob(&context, request, &job); !st.ok()) return Error(st);
  const ReproduceCommand command = ReproduceCommandOf(job.spec(), grpc_address);
  nlohmann::json body = {{"command", command.line}, {"notes", command.notes}};
  return Json(body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

}  // namespace

JsonApi::JsonApi(std::shared_ptr<grpc::Channel> channel, std::string grpc_address)
    : stub_(v1::CrIrl::NewStub(channel)), grpc_address_(std::move(grpc_address)) {}

HttpResponse JsonApi::Handle(const HttpRequest& req) const {
  // The API reads only: changes go through the gRPC API (crirl, the clients).
  if (req.method != "GET" && req.method != "HEAD") {
    HttpResponse r = Error(grpc::StatusCode::UNIMPLEMENTED, "the HTTP API is read-only (GET)");
    r.status = 405;
    r.headers.emplace_back("Allow", "GET");
    return r;
  }
  Query query{req.query};
  std::vector<std::string> parts = absl::StrSplit(req.path, '/', absl::SkipEmpty());
  // parts[0] == "api", parts[1] == "v1".
  if (parts.size() < 3 || parts[0] != "api" || parts[1] != "v1") {
    return Error(StatusCode::NOT_FOUND, absl::StrCat("no API route ", req.path));
  }
  v1::CrIrl::Stub* stub = stub_.get();
  const std::string& collection = parts[2];
  if (collection == "datasets" && parts.size() == 3) {
    v1::ListDatasetsRequest request;
    if (grpc::Status st = QueryToMessage(query, &request); !st.ok()) return Error(st);
    return Unary<v1::ListDatasetsRequest, v1::ListDatasetsResponse>(
        req, stub, &v1::CrIrl::Stub::ListDatasets, request);
  }
  if (collection == "datasets" && parts.size() == 4) {
    v1::GetDatasetRequest request;
    request.set_dataset_id(parts[3]);
    return Unary<v1::GetDatasetRequest, v1::DatasetInfo>(req, stub, &v1::CrIrl::Stub::GetDataset,
                                                         request);
  }
  if (collection == "jobs" && parts.size() == 3) {
    v1::ListJobsRequest request;
    if (grpc::Status st = QueryToMessage(query, &request); !st.ok()) return Error(st);
    return Unary<v1::ListJobsRequest, v1::ListJobsResponse>(req, stub, &v1::CrIrl::Stub::ListJobs,
                                                            request);
  }
  if (collection == "jobs" && parts.size() == 4) {
    v1::GetJobRequest request;
    request.set_job_id(parts[3]);
    return Unary<v1::GetJobRequest, v1::Job>(req, stub, &v1::CrIrl::Stub::GetJob, request);
  }
  if (collection == "jobs" && parts.size() == 5) {
    const std::string& id = parts[3];
    const std::string& what = parts[4];
    if (what == "events") return Events(req, stub, id, std::move(query));
    if (what == "result") return Result(req, stub, id, std::move(query));
    if (what == "reward.svg") return Svg(req, stub, id, std::move(query), true);
    if (what == "diagnostics.svg") return Svg(req, stub, id, std::move(query), false);
    if (what == "command") return Command(req, stub, id, grpc_address_);
  }
  return Error(StatusCode::NOT_FOUND, absl::StrCat("no API route ", req.path));
}

}  // namespace crirl::http
