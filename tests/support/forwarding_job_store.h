// A JobStore that forwards every call to another one: the base of test
// decorators that change one behaviour (GatedJobStore). A method added to
// JobStore gets its forwarder here, once.
#ifndef CRIRL_TESTS_SUPPORT_FORWARDING_JOB_STORE_H_
#define CRIRL_TESTS_SUPPORT_FORWARDING_JOB_STORE_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "server/jobs/job_store.h"

namespace crirl::testutil {

class ForwardingJobStore : public jobs::JobStore {
 public:
  explicit ForwardingJobStore(jobs::JobStore* base) : base_(base) {}

  absl::StatusOr<bool> PutDataset(const v1::DatasetInfo& info,
                                  const v1::store::DatasetContent& content) override {
    return base_->PutDataset(info, content);
  }
  absl::StatusOr<v1::DatasetInfo> GetDatasetInfo(const jobs::Scope& scope,
                                                 const std::string& id) override {
    return base_->GetDatasetInfo(scope, id);
  }
  absl::StatusOr<v1::store::DatasetContent> GetDatasetContent(const std::string& id) override {
    return base_->GetDatasetContent(id);
  }
  absl::StatusOr<std::vector<v1::DatasetInfo>> ListDatasets(const jobs::Scope& scope,
                                                             const std::string& after_id,
                                                             const std::string& after_tenant,
                                                             int32_t limit) override {
    return base_->ListDatasets(scope, after_id, after_tenant, limit);
  }
  absl::Status DeleteDataset(const jobs::Scope& scope, const std::string& id) override {
    return base_->DeleteDataset(scope, id);
  }
  absl::Status PutJob(const v1::Job& job) override { return base_->PutJob(job); }
  absl::StatusOr<v1::Job> GetJob(const std::string& id) override { return base_->GetJob(id); }
  absl::StatusOr<std::optional<v1::Job>> FindJobByRequestId(
      const std::string& tenant, const std::string& request_id) override {
    return base_->FindJobByRequestId(tenant, request_id);
  }
  absl::StatusOr<std::vector<v1::Job>> ListJobs(const jobs::Scope& scope, v1::JobState state,
                                                const std::string& dataset_id,
                                                const std::string& after_id,
                                                int32_t limit) override {
    return base_->ListJobs(scope, state, dataset_id, after_id, limit);
  }
  absl::Status DeleteJob(const std::string& id) override { return base_->DeleteJob(id); }
  absl::Status AppendEvent(const v1::JobEvent& event) override {
    return base_->AppendEvent(event);
  }
  absl::StatusOr<std::vector<v1::JobEvent>> ListEvents(const std::string& job_id,
                                                       int64_t after_sequence) override {
    return base_->ListEvents(job_id, after_sequence);
  }
  absl::Status PutResult(const std::string& job_id,
                         const v1::store::StoredResult& result) override {
    return base_->PutResult(job_id, result);
  }
  absl::StatusOr<v1::store::StoredResult> GetResult(const std::string& job_id) override {
    return base_->GetResult(job_id);
  }
  absl::Status CreateJob(const v1::Job& job, const std::string& message) override {
    return base_->CreateJob(job, message);
  }
  absl::StatusOr<v1::Job> UpdateJob(const std::string& job_id,
                                    const jobs::JobUpdate& update) override {
    return base_->UpdateJob(job_id, update);
  }
  absl::StatusOr<std::optional<jobs::ClaimedJob>> ClaimJob(const std::string& owner,
                                                           absl::Duration ttl,
                                                           const std::string& message) override {
    return base_->ClaimJob(owner, ttl, message);
  }
  absl::StatusOr<bool> RenewLease(const jobs::Lease& lease, absl::Duration ttl) override {
    return base_->RenewLease(lease, ttl);
  }
  absl::StatusOr<std::vector<jobs::Lease>> ListExpiredLeases(int32_t limit) override {
    return base_->ListExpiredLeases(limit);
  }
  absl::StatusOr<std::map<v1::JobState, int64_t>> CountJobs() override {
    return base_->CountJobs();
  }

 protected:
  jobs::JobStore* base() const { return base_; }

 private:
  jobs::JobStore* const base_;
};

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_FORWARDING_JOB_STORE_H_
