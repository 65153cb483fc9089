// The leases of a store whose every writer lives in one process (SQLite): a
// fresh token per claim and an expiry, kept in memory next to the rows (a
// restart loses them, and then every RUNNING job reads as expired, which is
// what recovery wants). Not thread-safe: the
// store's mutex guards it.
#ifndef CRIRL_SERVER_JOBS_LEASE_TABLE_H_
#define CRIRL_SERVER_JOBS_LEASE_TABLE_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "server/jobs/job_store.h"

namespace crirl::jobs {

class LeaseTable {
 public:
  // A new lease on `job_id` (the next token), live for `ttl`.
  Lease Grant(const std::string& job_id, absl::Duration ttl);

  // JobUpdate's fence (job_store.h) against the job's lease; `running` is
  // whether the job's stored state is RUNNING. OK for Fence::kNone.
  // FAILED_PRECONDITION "lease T of job 'J' lost (...)" when it fails.
  absl::Status CheckFence(const std::string& job_id, bool running, Fence fence,
                          int64_t token) const;

  // OK while `lease` is the job's live lease, else FAILED_PRECONDITION
  // "lease T of job 'J' lost".
  absl::Status CheckLive(const Lease& lease) const;
  // Makes the job's lease live for `ttl` from now (after CheckLive).
  void Extend(const std::string& job_id, absl::Duration ttl);

  // For a RUNNING job: its lease if it expired by `now`, token 0 when it has
  // none (a crashed process's job); nullopt while it is live.
  std::optional<Lease> Expired(const std::string& job_id, absl::Time now) const;

  // Forgets the job's lease (the job left RUNNING).
  void Release(const std::string& job_id) { held_.erase(job_id); }

 private:
  struct Held {
    int64_t token = 0;
    absl::Time expires;
  };
  std::map<std::string, Held> held_;
  int64_t last_token_ = 0;
};

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_LEASE_TABLE_H_
