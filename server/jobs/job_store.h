// Durable storage of datasets, jobs, job events and results, behind an
// interface so a PostgreSQL implementation can follow the embedded SQLite one
// (sqlite_job_store.h). Transport-free: messages are the protobuf types of
// proto/crirl/v1 (no gRPC).
#ifndef CRIRL_SERVER_JOBS_JOB_STORE_H_
#define CRIRL_SERVER_JOBS_JOB_STORE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"

namespace crirl::jobs {

class JobStore {
 public:
  virtual ~JobStore() = default;

  // Datasets are immutable and keyed by content id. Returns true if stored,
  // false if a dataset with this id already existed (nothing written).
  virtual absl::StatusOr<bool> PutDataset(const v1::DatasetInfo& info,
                                          const v1::store::DatasetContent& content) = 0;
  virtual absl::StatusOr<v1::DatasetInfo> GetDatasetInfo(const std::string& id) = 0;
  virtual absl::StatusOr<v1::store::DatasetContent> GetDatasetContent(const std::string& id) = 0;
  // Datasets ordered by id, strictly after `after_id` ("" = from the start).
  virtual absl::StatusOr<std::vector<v1::DatasetInfo>> ListDatasets(const std::string& after_id,
                                                                     int32_t limit) = 0;
  virtual absl::Status DeleteDataset(const std::string& id) = 0;  // NotFound if absent

  // Inserts or replaces the job (keyed by job_id). request_id, when not
  // empty, is unique: AlreadyExists if another job holds it.
  virtual absl::Status PutJob(const v1::Job& job) = 0;
  virtual absl::StatusOr<v1::Job> GetJob(const std::string& id) = 0;
  virtual absl::StatusOr<std::optional<v1::Job>> FindJobByRequestId(
      const std::string& request_id) = 0;
  // Jobs ordered by job_id, strictly after `after_id`; state UNSPECIFIED and
  // empty dataset_id match all.
  virtual absl::StatusOr<std::vector<v1::Job>> ListJobs(v1::JobState state,
                                                        const std::string& dataset_id,
                                                        const std::string& after_id,
                                                        int32_t limit) = 0;
  // Deletes the job, its events and its result. NotFound if absent.
  virtual absl::Status DeleteJob(const std::string& id) = 0;

  // Events of a job, sequence numbers strictly increasing from 1.
  virtual absl::Status AppendEvent(const v1::JobEvent& event) = 0;
  virtual absl::StatusOr<std::vector<v1::JobEvent>> ListEvents(const std::string& job_id,
                                                               int64_t after_sequence) = 0;

  virtual absl::Status PutResult(const std::string& job_id,
                                 const v1::store::StoredResult& result) = 0;
  virtual absl::StatusOr<v1::store::StoredResult> GetResult(const std::string& job_id) = 0;
};

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_JOB_STORE_H_
