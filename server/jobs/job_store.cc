#include "server/jobs/job_store.h"

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"

namespace crirl::jobs {

absl::StatusOr<bool> JobStore::PutSerializedDataset(const v1::DatasetInfo& info,
                                                    std::string_view content_bytes) {
  v1::store::DatasetContent content;
  if (!content.ParseFromArray(content_bytes.data(), static_cast<int>(content_bytes.size()))) {
    return absl::DataLossError(
        absl::StrCat("dataset '", info.dataset_id(), "': the content bytes do not parse"));
  }
  return PutDataset(info, content);
}

v1::JobEvent MakeJobEvent(const v1::Job& job, int64_t sequence, const std::string& message,
                          const std::string& summary_json) {
  const int64_t ns = absl::ToUnixNanos(absl::Now());
  v1::JobEvent event;
  event.set_job_id(job.job_id());
  event.set_sequence(sequence);
  event.mutable_time()->set_seconds(ns / 1000000000);
  event.mutable_time()->set_nanos(static_cast<int32_t>(ns % 1000000000));
  event.set_state(job.state());
  event.set_phase(job.phase());
  event.set_progress(job.progress());
  event.set_message(message);
  event.set_summary_json(summary_json);
  return event;
}

absl::Status CheckNextSequence(const v1::JobEvent& event, int64_t last) {
  if (event.sequence() == last) {
    return absl::AlreadyExistsError(absl::StrCat("event ", event.sequence(), " of job '",
                                                 event.job_id(), "' already exists"));
  }
  if (event.sequence() != last + 1) {
    return absl::FailedPreconditionError(absl::StrCat(
        "event sequence ", event.sequence(), " for job '", event.job_id(), "', expected ", last + 1));
  }
  return absl::OkStatus();
}

}  // namespace crirl::jobs
