// An in-memory JobStore with the SqliteJobStore's contract (ordering,
// NotFound / AlreadyExists / FailedPrecondition cases, strictly increasing
// event sequences), for unit tests of one layer that need no persistence.
// Can be told to fail the next call of a kind, to test error paths.
#ifndef CRIRL_TESTS_SUPPORT_FAKE_JOB_STORE_H_
#define CRIRL_TESTS_SUPPORT_FAKE_JOB_STORE_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/jobs/job_store.h"
#include "server/jobs/lease_table.h"

namespace crirl::testutil {

class FakeJobStore final : public jobs::JobStore {
 public:
  // The next PutResult / AppendEvent fails with `status` (once).
  void FailNextPutResult(absl::Status status);
  void FailNextAppendEvent(absl::Status status);

  absl::StatusOr<bool> PutDataset(const v1::DatasetInfo& info,
                                  const v1::store::DatasetContent& content) override;
  absl::StatusOr<v1::DatasetInfo> GetDatasetInfo(const jobs::Scope& scope,
                                                 const std::string& id) override;
  absl::StatusOr<v1::store::DatasetContent> GetDatasetContent(const std::string& id) override;
  absl::StatusOr<std::vector<v1::DatasetInfo>> ListDatasets(const jobs::Scope& scope,
                                                             const std::string& after_id,
                                                             int32_t limit) override;
  absl::Status DeleteDataset(const jobs::Scope& scope, const std::string& id) override;
  absl::Status PutJob(const v1::Job& job) override;
  absl::StatusOr<v1::Job> GetJob(const std::string& id) override;
  absl::StatusOr<std::optional<v1::Job>> FindJobByRequestId(
      const std::string& tenant, const std::string& request_id) override;
  absl::StatusOr<std::vector<v1::Job>> ListJobs(const jobs::Scope& scope, v1::JobState state, const std::string& dataset_id,
                                                const std::string& after_id,
                                                int32_t limit) override;
  absl::Status DeleteJob(const std::string& id) override;
  absl::Status AppendEvent(const v1::JobEvent& event) override;
  absl::StatusOr<std::vector<v1::JobEvent>> ListEvents(const std::string& job_id,
                                                       int64_t after_sequence) override;
  absl::Status PutResult(const std::string& job_id,
                         const v1::store::StoredResult& result) override;
  absl::StatusOr<v1::store::StoredResult> GetResult(const std::string& job_id) override;

  absl::Status CreateJob(const v1::Job& job, const std::string& message) override;
  absl::StatusOr<v1::Job> UpdateJob(const std::string& job_id,
                                    const jobs::JobUpdate& update) override;
  absl::StatusOr<std::optional<jobs::ClaimedJob>> ClaimJob(const std::string& owner,
                                                           absl::Duration ttl,
                                                           const std::string& message) override;
  absl::StatusOr<bool> RenewLease(const jobs::Lease& lease, absl::Duration ttl) override;
  absl::StatusOr<std::vector<jobs::Lease>> ListExpiredLeases(int32_t limit) override;
  absl::StatusOr<std::map<v1::JobState, int64_t>> CountJobs() override;

 private:
  // Appends the next event of a job (mu_ held).
  absl::Status AppendNextLocked(const v1::Job& job, const std::string& message,
                                const std::string& summary_json)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  jobs::LeaseTable leases_ ABSL_GUARDED_BY(mu_);

  struct Dataset {
    v1::DatasetInfo info;
    v1::store::DatasetContent content;
  };
  absl::Mutex mu_;
  // Keyed by dataset id + '\0' + tenant: ordered by id, then tenant.
  std::map<std::string, Dataset> datasets_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, v1::Job> jobs_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, std::vector<v1::JobEvent>> events_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, v1::store::StoredResult> results_ ABSL_GUARDED_BY(mu_);
  absl::Status fail_put_result_ ABSL_GUARDED_BY(mu_);
  absl::Status fail_append_event_ ABSL_GUARDED_BY(mu_);
};

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_FAKE_JOB_STORE_H_
