// An upper estimate of a job's peak memory from the dataset's header and
// counts and the job's spec alone, so SubmitJob can refuse (with
// RESOURCE_EXHAUSTED naming the field) what would exhaust the machine before
// anything large is allocated, on the request thread or on a worker.
//
// The terms follow the allocations of core/crirl.cc and
// core/continuous/continuous_crirl.cc: the dense feature matrix (tabular policies use
// the |S| x |S| identity), the |S| x |A| policy and reward tables, the
// |D| x k score matrix over active parameters, the dense solver's |D|^2
// bases, the k x k Hessians (and the per-episode cache), the continuous
// policy's action_dim^2 covariance and per-episode parameter^2 matrices (the
// RBF policy: k = centres_per_dim^state_dim, and its n x k feature matrix), the
// k-NN index, and a few copies of the dataset itself. Each term is counted
// with the number of copies the core holds at once; the estimate is meant to
// be within a small factor of the measured peak (docs/operations.md), never
// far below it.
#ifndef CRIRL_SERVER_JOBS_JOB_MEMORY_H_
#define CRIRL_SERVER_JOBS_JOB_MEMORY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "crirl/v1/crirl.pb.h"

namespace crirl::jobs {

struct JobMemoryTerm {
  std::string field;  // what the client controls, e.g. "header.finite.num_states"
  std::string what;   // "policy features: 50000 x 50000 doubles"
  double bytes = 0;   // double: products of client-sent sizes overflow int64
};

struct JobMemoryEstimate {
  std::vector<JobMemoryTerm> terms;
  double total_bytes = 0;
  // The largest term (terms must not be empty).
  const JobMemoryTerm& Largest() const;
};

// Never fails: sizes are taken as sent (the header was validated at upload).
// A bootstrap (spec.bootstrap_replicates > 0) adds one term,
// "spec.bootstrap_replicates": the replicate solves that run at once on
// `bootstrap_threads` threads beyond the first, and the replicates' rewards.
JobMemoryEstimate EstimateJobMemory(const v1::DatasetInfo& dataset, const v1::JobSpec& spec,
                                    int32_t bootstrap_threads = 1);

// INVALID_ARGUMENT naming spec.bootstrap_replicates when the spec asks for
// more replicates than `max_replicates` (the server's
// --max-bootstrap-replicates).
absl::Status CheckBootstrapReplicates(const v1::JobSpec& spec, int32_t max_replicates);

// RESOURCE_EXHAUSTED when the estimate exceeds `limit_bytes`, naming the
// largest term's field, the estimate and the limit.
// What the estimate cannot meaningfully count, refused by field before it
// is made: an RBF grid of more centres (centres_per_dim^state_dim) than the
// core's RbfPolicyOptions::max_centres is INVALID_ARGUMENT naming
// spec.gaussian_rbf.centres_per_dim (it was a 3e44 GiB estimate).
absl::Status CheckJobShape(const v1::DatasetInfo& dataset, const v1::JobSpec& spec);

absl::Status CheckJobMemory(const JobMemoryEstimate& estimate, int64_t limit_bytes);

// "1.5 GiB", "320.0 MiB", "12 KiB".
std::string FormatBytes(double bytes);

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_JOB_MEMORY_H_
