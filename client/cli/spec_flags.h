// The solver options of `crirl solve`, `submit` and `run`, declared once.
//
// Every flag here sets one field of a wire v1::JobSpec (crirl.proto), and
// every command resolves that spec with the server's own conversion,
// convert::ToJobOptions (proto/convert/job_spec.h): `crirl solve` in
// process, `submit`/`run` on the server. So a flag means the same thing both
// ways (issue 21: `--alpha 0` did not).
//
//   both domains   --theta, --criterion, --solver, --sdp-epsilon, --eco-r,
//                  --eco-q-tolerance, --eco-r-tolerance, --definiteness-ratio,
//                  --l2 (JobSpec.bc_l2: behavioural cloning's L2, or the
//                  continuous fit's ridge), --bootstrap, --bootstrap-level
//                  (episode bootstrap intervals, issue 25), --seed (the
//                  job's seed: the bootstrap's resampling)
//   finite only    --eps, --occupancy, --unvisited-penalty
//   continuous     --sigma, --diagonal-gain, --policy, --rbf-centres,
//                  --rbf-width, --rbf-bias, --bc-ridge (= --l2),
//                  --value-estimator, --value-neighbors, --value-bandwidth,
//                  --value-bandwidth-rule, --neighbors, --state-bandwidth,
//                  --action-bandwidth, --penalize, --alpha,
//                  --penalty-neighbors, --penalty-bandwidth, --max-samples
//
// A flag of the other domain is an error naming it (OtherDomainFlag); a
// value that the wire would read as "the default" (0 for a bandwidth, a
// neighbour count, --rbf-centres) but the solver rejects is refused here,
// naming the flag, so that it cannot silently become the default remotely.
#ifndef CRIRL_CLIENT_CLI_SPEC_FLAGS_H_
#define CRIRL_CLIENT_CLI_SPEC_FLAGS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "crirl/v1/crirl.pb.h"
#include "proto/convert/job_spec.h"

namespace crirl::cli {

struct SpecFlags {
  // Finite domains.
  double eps = 0.0;
  std::string occupancy = "state-times-policy";
  std::optional<double> unvisited_penalty;
  // Both.
  std::string theta;  // CSV path
  std::string criterion = "tr-proj", solver = "auto", eco_r = "model-free";
  std::optional<double> l2, sdp_epsilon, eco_q_tolerance, eco_r_tolerance, definiteness_ratio;
  // Continuous domains.
  std::vector<double> sigma;  // empty = 1; one value = every action component
  bool diagonal_gain = false;
  std::string policy = "linear";
  std::optional<int32_t> rbf_centres;
  std::optional<double> rbf_width;
  bool rbf_bias = false;
  std::optional<double> bc_ridge;
  std::string value_estimator = "kernel-importance", value_bandwidth_rule = "median";
  std::optional<int32_t> value_neighbors;
  std::optional<double> value_bandwidth;
  std::optional<int32_t> neighbors, penalty_neighbors;
  std::optional<double> state_bandwidth, action_bandwidth, alpha, penalty_bandwidth;
  bool penalize = false;
  std::optional<int64_t> max_samples;
  std::string absorbing_rule = "best";
  std::optional<double> absorbing_margin;
  std::string generalize = "scaled-knn";
  std::optional<int32_t> basis_size, holdout_folds;
  // Both: the episode bootstrap and the job's seed.
  std::optional<int32_t> bootstrap;
  std::optional<double> bootstrap_level;
  uint64_t seed = 0;

  // Filled by AddSpecFlags: which flag belongs to which domain, so that a
  // flag given can be told from a default.
  std::vector<const CLI::Option*> finite_only, continuous_only;
};

// Declares the flags above on `app` (finite-only and continuous flags in
// their own help groups). `flags` must outlive `app`'s parse.
void AddSpecFlags(CLI::App* app, SpecFlags* flags);

// The first flag given on the command line that does not apply to a dataset
// of this domain, or "" when there is none.
std::string OtherDomainFlag(const SpecFlags& flags, bool continuous);

// The wire spec of the flags for a dataset with `header` (its domain picks
// the policy model; its action_dim spreads one --sigma over every action
// component). InvalidArgument naming the flag for a flag of the other
// domain (`domain_text` completes "FLAG applies to finite ... only"), an
// unreadable --theta, a bad choice or a value the wire cannot carry.
// dataset_id is left empty.
absl::StatusOr<v1::JobSpec> BuildSpec(const SpecFlags& flags, const v1::DatasetHeader& header,
                                      const std::string& domain_text = "datasets");

// How an error names the option it is about.
enum class FieldNames {
  kWire,  // "--alpha (spec.knn.alpha): ..." (submit, run: the server's field)
  kCore,  // "--alpha (penalty.alpha): ..."  (solve: the solver's option)
};

// An error of convert::ToJobOptions or the server ("spec.knn.alpha: ...",
// "spec: eco_q.relative_tolerance: ...") rewritten to name the flag that
// sets the field.
absl::Status NameSpecFlag(const absl::Status& st, FieldNames names = FieldNames::kWire);

// What a command runs for data with `header`: BuildSpec, then the server's
// convert::ToJobOptions, its errors naming the flag (NameSpecFlag). `crirl
// solve` calls this with FieldNames::kCore; the server does the second half
// for `submit`/`run`.
absl::StatusOr<convert::JobOptions> ResolveSpecFlags(const SpecFlags& flags,
                                                     const v1::DatasetHeader& header,
                                                     FieldNames names = FieldNames::kCore,
                                                     const std::string& domain_text = "datasets");

// An option error or advice of the core ("state_bandwidth: ...", "loosen
// eco_q.relative_tolerance") rewritten to name the flag that sets it
// ("--state-bandwidth (state_bandwidth): ...", "loosen --eco-q-tolerance").
absl::Status NameTheFlag(const absl::Status& st);

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_SPEC_FLAGS_H_
