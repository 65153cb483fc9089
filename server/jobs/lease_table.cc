#include "server/jobs/lease_table.h"

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"

namespace crirl::jobs {

Lease LeaseTable::Grant(const std::string& job_id, absl::Duration ttl) {
  const Lease lease{job_id, ++last_token_};
  held_[job_id] = Held{lease.token, absl::Now() + ttl};
  return lease;
}

absl::Status LeaseTable::CheckFence(const std::string& job_id, bool running, Fence fence,
                                    int64_t token) const {
  if (fence == Fence::kNone) return absl::OkStatus();
  const auto held = held_.find(job_id);
  const bool expired = held == held_.end() || held->second.expires <= absl::Now();
  const int64_t held_token = held == held_.end() ? 0 : held->second.token;
  const bool ok =
      running && held_token == token && (fence == Fence::kLeaseHeld ? !expired : expired);
  if (ok) return absl::OkStatus();
  return absl::FailedPreconditionError(
      absl::StrCat("lease ", token, " of job '", job_id, "' lost (",
                   running ? "claimed again or expired" : "job no longer running", ")"));
}

absl::Status LeaseTable::CheckLive(const Lease& lease) const {
  const auto held = held_.find(lease.job_id);
  if (held == held_.end() || held->second.token != lease.token ||
      held->second.expires <= absl::Now()) {
    return absl::FailedPreconditionError(
        absl::StrCat("lease ", lease.token, " of job '", lease.job_id, "' lost"));
  }
  return absl::OkStatus();
}

void LeaseTable::Extend(const std::string& job_id, absl::Duration ttl) {
  held_[job_id].expires = absl::Now() + ttl;
}

std::optional<Lease> LeaseTable::Expired(const std::string& job_id, absl::Time now) const {
  const auto held = held_.find(job_id);
  if (held == held_.end()) return Lease{job_id, 0};
  if (held->second.expires <= now) return Lease{job_id, held->second.token};
  return std::nullopt;
}

}  // namespace crirl::jobs
