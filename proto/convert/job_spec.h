// Job spec -> core options, checked against the dataset's header. Errors are
// InvalidArgument naming "spec.<field>" for values out of range or a policy
// kind that does not fit the domain.
#ifndef CRIRL_PROTO_CONVERT_JOB_SPEC_H_
#define CRIRL_PROTO_CONVERT_JOB_SPEC_H_

#include <span>
#include <string_view>
#include <variant>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/knn_reward.h"
#include "core/crirl.h"
#include "crirl/v1/crirl.pb.h"

namespace crirl::convert {

// Options for a finite dataset.
absl::StatusOr<CrIrlOptions> ToFiniteOptions(const v1::JobSpec& spec,
                                             const v1::DatasetHeader& header);

// Options for a continuous dataset. gaussian_linear (or no policy): sigma =
// per-action standard deviations (empty = 1), covariance diag(sigma^2); knn
// fields at 0 take the defaults (neighbors 2, bandwidths 4, penalty
// neighbors 5); alpha unset takes 0.5 (an explicit 0 is alpha 0).
absl::StatusOr<ContinuousCrIrlOptions> ToContinuousOptions(const v1::JobSpec& spec,
                                                           const v1::DatasetHeader& header);

// The options of a job, of the kind its dataset's domain calls for: one
// conversion per job (SubmitJob converts, the worker runs what it got).
using JobOptions = std::variant<CrIrlOptions, ContinuousCrIrlOptions>;
absl::StatusOr<JobOptions> ToJobOptions(const v1::JobSpec& spec, const v1::DatasetHeader& header);

// A core option path a failed job's message may name and the JobSpec field
// that sets it: the one table of core path -> wire field, beside the
// conversion it inverts. Dotted paths only, which no prose word matches.
// The CLI names the flag of each of these wire fields (cli::NameTheFlag).
struct CoreOptionField {
  std::string_view core_path;   // "eco_q.relative_tolerance"
  std::string_view spec_field;  // "spec.eco_q_tolerance"
};
std::span<const CoreOptionField> CoreOptionFields();

// A failed job's status as a client should read it: the core's option
// paths its message names ("loosen eco_q.relative_tolerance") become the
// JobSpec fields that set them ("spec.eco_q_tolerance", CoreOptionFields),
// and an empty ECO-R space also names the dataset's state features (with
// one-hot features every visited pair has its own policy parameter). The
// code is kept.
absl::Status ForClient(const absl::Status& core_failure);

// kNN reward options <-> their wire form (0 = the core default; alpha:
// unset = the core default).
KnnRewardOptions ToKnnOptions(const v1::KnnRewardSpec& spec);
v1::KnnRewardSpec FromKnnOptions(const KnnRewardOptions& options);

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_JOB_SPEC_H_
