// What the job layer reports for monitoring, as a small observer interface
// so the layer stays free of any metrics library (the Prometheus
// implementation lives in server/metrics/). Every method has a no-op
// default; calls come from worker and lease threads, so implementations must
// be thread-safe.
#ifndef CRIRL_SERVER_JOBS_JOB_METRICS_H_
#define CRIRL_SERVER_JOBS_JOB_METRICS_H_

#include <cstdint>
#include <map>
#include <string>

#include "crirl/v1/crirl.pb.h"

namespace crirl::jobs {

class JobMetrics {
 public:
  virtual ~JobMetrics() = default;
  // This replica claimed a queued job (a new lease).
  virtual void LeaseClaimed() {}
  // A heartbeat extended a lease this replica holds.
  virtual void LeaseRenewed() {}
  // This replica re-queued (or cancelled) a job whose lease had expired.
  virtual void LeaseExpired() {}
  // A lease this replica held was lost (expired and taken over): the run is
  // abandoned without writing.
  virtual void LeaseLost() {}
  // A run spent `seconds` in core phase `phase` ("" before the first one).
  virtual void PhaseFinished(const std::string& phase, double seconds) {}
  // A run of this replica ended the job in `state`.
  virtual void JobFinished(v1::JobState state) {}
  // Jobs per state in the whole store (all replicas), refreshed periodically.
  virtual void JobCounts(const std::map<v1::JobState, int64_t>& counts) {}
  // Workers of this replica running a job, out of `total`.
  virtual void BusyWorkers(int32_t busy, int32_t total) {}
};

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_JOB_METRICS_H_
