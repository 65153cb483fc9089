#include "proto/convert/convert.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <utility>
#include <vector>

#include <openssl/evp.h>

#include "absl/strings/str_cat.h"
#include "client/io/result_json.h"
#include "core/status_macros.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"

namespace crirl::convert {
namespace {

using google::protobuf::io::CodedOutputStream;

absl::Status Invalid(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
}

std::string Range(int64_t lo, int64_t hi) { return absl::StrCat("[", lo, ", ", hi, ")"); }

// Bytes a length-delimited field of `payload` bytes adds to its parent
// (one-byte tag: every field number used here is < 16).
int64_t DelimitedFieldSize(size_t payload) {
  return 1 + CodedOutputStream::VarintSize64(payload) + static_cast<int64_t>(payload);
}

absl::Status ValidateFiniteDomain(const v1::FiniteDomain& d) {
  if (d.num_states() <= 0) {
    return Invalid("header.finite.num_states", absl::StrCat(d.num_states(), " must be > 0"));
  }
  if (d.num_actions() <= 0) {
    return Invalid("header.finite.num_actions", absl::StrCat(d.num_actions(), " must be > 0"));
  }
  if (d.state_features_size() > 0) {
    if (d.state_features_size() != d.num_states()) {
      return Invalid("header.finite.state_features",
                     absl::StrCat(d.state_features_size(), " rows, expected num_states = ",
                                  d.num_states()));
    }
    const int width = d.state_features(0).values_size();
    if (width == 0) return Invalid("header.finite.state_features[0]", "row is empty");
    for (int s = 0; s < d.state_features_size(); ++s) {
      const v1::FeatureRow& row = d.state_features(s);
      const std::string field = absl::StrCat("header.finite.state_features[", s, "]");
      if (row.values_size() != width) {
        return Invalid(field, absl::StrCat(row.values_size(), " values, expected ", width,
                                           " (the width of row 0)"));
      }
      for (int f = 0; f < width; ++f) {
        if (!std::isfinite(row.values(f))) {
          return Invalid(absl::StrCat(field, ".values[", f, "]"),
                         absl::StrCat(row.values(f), " is not finite"));
        }
      }
    }
  }
  if (d.has_absorbing_state() &&
      (d.absorbing_state() < -1 || d.absorbing_state() >= d.num_states())) {
    return Invalid("header.finite.absorbing_state",
                   absl::StrCat(d.absorbing_state(), " is out of range [-1, ", d.num_states(),
                                ")"));
  }
  return absl::OkStatus();
}

int32_t AbsorbingState(const v1::FiniteDomain& d) {
  return d.has_absorbing_state() ? d.absorbing_state() : -1;
}

}  // namespace

// ------------------------------------------------------------------ header

absl::Status ValidateHeader(const v1::DatasetHeader& header) {
  switch (header.domain_case()) {
    case v1::DatasetHeader::kFinite:
      CRIRL_RETURN_IF_ERROR(ValidateFiniteDomain(header.finite()));
      break;
    case v1::DatasetHeader::kContinuous:
      if (header.continuous().state_dim() <= 0) {
        return Invalid("header.continuous.state_dim",
                       absl::StrCat(header.continuous().state_dim(), " must be > 0"));
      }
      if (header.continuous().action_dim() <= 0) {
        return Invalid("header.continuous.action_dim",
                       absl::StrCat(header.continuous().action_dim(), " must be > 0"));
      }
      break;
    default:
      return Invalid("header.domain", "one of finite or continuous is required");
  }
  if (!(header.gamma() > 0.0 && header.gamma() <= 1.0)) {
    return Invalid("header.gamma", absl::StrCat(header.gamma(), " is outside (0, 1]"));
  }
  if (header.horizon() < 0) {
    return Invalid("header.horizon", absl::StrCat(header.horizon(), " must be >= 0"));
  }
  return absl::OkStatus();
}

// ------------------------------------------------------------------ builder

absl::StatusOr<DatasetBuilder> DatasetBuilder::Create(const v1::DatasetHeader& header) {
  CRIRL_RETURN_IF_ERROR(ValidateHeader(header));
  DatasetBuilder b;
  *b.content_.mutable_header() = header;
  // The integrity fields describe the transfer, not the data: the stored
  // content (and so the id) is the same with or without them.
  b.content_.mutable_header()->clear_expected_sha256();
  b.content_.mutable_header()->clear_expected_num_steps();
  b.finite_ = header.has_finite();
  b.size_bytes_ = DelimitedFieldSize(b.content_.header().ByteSizeLong());
  return b;
}

int64_t DatasetBuilder::num_steps() const { return num_steps_; }
int64_t DatasetBuilder::num_episodes() const { return episodes_; }
int64_t DatasetBuilder::size_bytes() const { return size_bytes_; }

void DatasetBuilder::CountStep(const google::protobuf::MessageLite& step) {
  size_bytes_ += DelimitedFieldSize(step.ByteSizeLong());
  ++num_steps_;
}

absl::StatusOr<int64_t> DatasetBuilder::CheckOrder(const std::string& field, int64_t episode,
                                                   int32_t t, bool has_reward, bool done) {
  const bool same = episodes_ > 0 && episode == last_episode_;
  if (same) {
    if (last_done_) {
      return Invalid(absl::StrCat(field, ".episode"),
                     absl::StrCat("episode ", episode,
                                  " continues after its done step (done is only allowed on "
                                  "the last step of an episode)"));
    }
  } else {
    if (episodes_ > 0) seen_episodes_.insert(last_episode_);
    if (seen_episodes_.count(episode) > 0) {
      return Invalid(absl::StrCat(field, ".episode"),
                     absl::StrCat("episode ", episode, " reappears after episode ", last_episode_,
                                  " (the steps of an episode must be contiguous)"));
    }
    expected_t_ = 0;
  }
  if (t != expected_t_) {
    return Invalid(absl::StrCat(field, ".t"),
                   absl::StrCat(t, ", expected ", expected_t_, " (episode ", episode,
                                " in time order from 0)"));
  }
  const int reward_flag = has_reward ? 1 : 0;
  if (have_reward_ >= 0 && reward_flag != have_reward_) {
    return Invalid(absl::StrCat(field, ".reward"),
                   has_reward ? "present, but earlier steps carry none (rewards on every step "
                                "or none)"
                              : "missing, but earlier steps carry one (rewards on every step "
                                "or none)");
  }
  // Only now that the step is accepted does the builder's state move on.
  have_reward_ = reward_flag;
  if (!same) {
    last_episode_ = episode;
    ++episodes_;
  }
  ++expected_t_;
  last_done_ = done;
  return episodes_ - 1;
}

absl::Status DatasetBuilder::AddFinite(const v1::StepChunk& chunk) {
  if (chunk.continuous_steps_size() > 0) {
    return Invalid("chunk.continuous_steps", "the dataset is finite; send finite_steps");
  }
  const v1::FiniteDomain& d = content_.header().finite();
  for (int i = 0; i < chunk.finite_steps_size(); ++i) {
    const v1::FiniteStep& step = chunk.finite_steps(i);
    const std::string field = absl::StrCat("chunk.finite_steps[", i, "]");
    if (step.state() < 0 || step.state() >= d.num_states()) {
      return Invalid(absl::StrCat(field, ".state"),
                     absl::StrCat(step.state(), " is out of range ", Range(0, d.num_states())));
    }
    if (step.action() < 0 || step.action() >= d.num_actions()) {
      return Invalid(absl::StrCat(field, ".action"),
                     absl::StrCat(step.action(), " is out of range ", Range(0, d.num_actions())));
    }
    if (step.has_reward() && !std::isfinite(step.reward())) {
      return Invalid(absl::StrCat(field, ".reward"),
                     absl::StrCat(step.reward(), " is not finite"));
    }
    CRIRL_ASSIGN_OR_RETURN(
        const int64_t episode,
        CheckOrder(field, step.episode(), step.t(), step.has_reward(), step.done()));
    v1::FiniteStep* stored = content_.add_finite_steps();
    *stored = step;
    stored->set_episode(episode);
    CountStep(*stored);
  }
  return absl::OkStatus();
}

absl::Status DatasetBuilder::AddContinuous(const v1::StepChunk& chunk) {
  if (chunk.finite_steps_size() > 0) {
    return Invalid("chunk.finite_steps", "the dataset is continuous; send continuous_steps");
  }
  const v1::ContinuousDomain& d = content_.header().continuous();
  for (int i = 0; i < chunk.continuous_steps_size(); ++i) {
    const v1::ContinuousStep& step = chunk.continuous_steps(i);
    const std::string field = absl::StrCat("chunk.continuous_steps[", i, "]");
    if (step.state_size() != d.state_dim()) {
      return Invalid(absl::StrCat(field, ".state"),
                     absl::StrCat(step.state_size(), " values, expected state_dim = ",
                                  d.state_dim()));
    }
    if (step.action_size() != d.action_dim()) {
      return Invalid(absl::StrCat(field, ".action"),
                     absl::StrCat(step.action_size(), " values, expected action_dim = ",
                                  d.action_dim()));
    }
    for (int k = 0; k < step.state_size(); ++k) {
      if (!std::isfinite(step.state(k))) {
        return Invalid(absl::StrCat(field, ".state[", k, "]"),
                       absl::StrCat(step.state(k), " is not finite"));
      }
    }
    for (int k = 0; k < step.action_size(); ++k) {
      if (!std::isfinite(step.action(k))) {
        return Invalid(absl::StrCat(field, ".action[", k, "]"),
                       absl::StrCat(step.action(k), " is not finite"));
      }
    }
    if (step.has_reward() && !std::isfinite(step.reward())) {
      return Invalid(absl::StrCat(field, ".reward"),
                     absl::StrCat(step.reward(), " is not finite"));
    }
    CRIRL_ASSIGN_OR_RETURN(
        const int64_t episode,
        CheckOrder(field, step.episode(), step.t(), step.has_reward(), step.done()));
    v1::ContinuousStep* stored = content_.add_continuous_steps();
    *stored = step;
    stored->set_episode(episode);
    CountStep(*stored);
  }
  return absl::OkStatus();
}

absl::Status DatasetBuilder::Add(const v1::StepChunk& chunk) {
  if (!error_.ok()) return error_;
  if (finished_) {
    error_ = absl::FailedPreconditionError("dataset builder: Add after Finish");
    return error_;
  }
  error_ = finite_ ? AddFinite(chunk) : AddContinuous(chunk);
  return error_;
}

absl::StatusOr<v1::store::DatasetContent> DatasetBuilder::Finish(v1::DatasetInfo* info) {
  if (!error_.ok()) return error_;
  if (finished_) {
    error_ = absl::FailedPreconditionError("dataset builder: Finish called twice");
    return error_;
  }
  if (num_steps_ == 0) return Invalid("dataset", "no steps were uploaded");
  finished_ = true;
  const std::string bytes = SerializeDeterministic(content_);
  if (info != nullptr) {
    info->set_dataset_id(ContentId(bytes));
    *info->mutable_header() = content_.header();
    info->set_num_episodes(episodes_);
    info->set_num_steps(num_steps_);
    info->set_size_bytes(static_cast<int64_t>(bytes.size()));
  }
  return std::move(content_);
}

// ------------------------------------------------------------------ ids

std::string ContentId(const std::string& bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  // EVP_Digest only fails on allocation failure inside OpenSSL; an id of
  // zeros would then collide, so fail loudly rather than silently.
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1) {
    std::fprintf(stderr, "crirl: EVP_Digest(sha256) failed\n");
    std::abort();
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out = "sha256:";
  out.reserve(7 + 2 * length);
  for (unsigned int i = 0; i < length; ++i) {
    out.push_back(kHex[digest[i] >> 4]);
    out.push_back(kHex[digest[i] & 0xf]);
  }
  return out;
}

std::string SerializeDeterministic(const google::protobuf::MessageLite& message) {
  std::string out;
  {
    google::protobuf::io::StringOutputStream stream(&out);
    CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    // Sizes every sub-message first, then writes through the stream's
    // deterministic flag (map entries in key order).
    message.SerializeToCodedStream(&coded);
  }
  return out;
}

// ------------------------------------------------------------------ datasets

absl::StatusOr<FiniteDataset> ToFiniteDataset(const v1::store::DatasetContent& content) {
  if (!content.header().has_finite()) {
    return Invalid("header.domain", "the dataset is not finite");
  }
  const v1::FiniteDomain& d = content.header().finite();
  FiniteDataset out;
  out.num_states = d.num_states();
  out.num_actions = d.num_actions();
  out.gamma = content.header().gamma();
  int64_t current = -1;
  for (const v1::FiniteStep& step : content.finite_steps()) {
    if (out.episodes.empty() || step.episode() != current) {
      out.episodes.emplace_back();
      current = step.episode();
    }
    Step s;
    s.state = step.state();
    s.action = step.action();
    if (step.has_reward()) s.reward = step.reward();
    out.episodes.back().steps.push_back(s);
    out.episodes.back().terminated = step.done();
  }
  CRIRL_RETURN_IF_ERROR(ValidateDataset(out));
  return out;
}

absl::StatusOr<ContinuousDataset> ToContinuousDataset(const v1::store::DatasetContent& content) {
  if (!content.header().has_continuous()) {
    return Invalid("header.domain", "the dataset is not continuous");
  }
  const int32_t sd = content.header().continuous().state_dim();
  const int32_t ad = content.header().continuous().action_dim();
  ContinuousDataset out;
  out.state_dim = sd;
  out.action_dim = ad;
  out.gamma = content.header().gamma();
  const auto& steps = content.continuous_steps();
  for (int begin = 0; begin < steps.size();) {
    int end = begin;
    while (end < steps.size() && steps[end].episode() == steps[begin].episode()) ++end;
    const int n = end - begin;
    ContinuousEpisode e;
    e.states.resize(n, sd);
    e.actions.resize(n, ad);
    const bool rewards = steps[begin].has_reward();
    if (rewards) e.rewards.resize(n);
    for (int i = 0; i < n; ++i) {
      const v1::ContinuousStep& s = steps[begin + i];
      if (s.state_size() != sd || s.action_size() != ad) {
        return Invalid(absl::StrCat("continuous_steps[", begin + i, "]"),
                       "dimensions do not match the header");
      }
      for (int k = 0; k < sd; ++k) e.states(i, k) = s.state(k);
      for (int k = 0; k < ad; ++k) e.actions(i, k) = s.action(k);
      if (rewards) {
        e.rewards(i) = s.has_reward() ? s.reward() : std::numeric_limits<double>::quiet_NaN();
      }
    }
    e.terminated = steps[end - 1].done();
    out.episodes.push_back(std::move(e));
    begin = end;
  }
  CRIRL_RETURN_IF_ERROR(ValidateContinuousDataset(out));
  return out;
}

Matrix StateFeatures(const v1::FiniteDomain& domain) {
  if (domain.state_features_size() == 0) return Matrix();
  const int rows = domain.state_features_size();
  const int cols = domain.state_features(0).values_size();
  Matrix m(rows, cols);
  for (int s = 0; s < rows; ++s) {
    const v1::FeatureRow& row = domain.state_features(s);
    for (int f = 0; f < cols; ++f) {
      m(s, f) = f < row.values_size() ? row.values(f) : 0.0;
    }
  }
  return m;
}

// ------------------------------------------------------------------ options

namespace {

// ECO-R mode, criterion, tolerances and the tr-heu ratio: the part of a
// JobSpec that means the same for finite and continuous jobs.
absl::Status ApplySharedOptions(const v1::JobSpec& spec, EcoQOptions* eco_q, EcoROptions* eco_r,
                                SelectionOptions* selection, SolverPath* solver) {
  switch (spec.solver()) {
    case v1::SOLVER_PATH_UNSPECIFIED:
    case v1::SOLVER_PATH_AUTO:
      *solver = SolverPath::kAuto;
      break;
    case v1::SOLVER_PATH_REDUCED:
      *solver = SolverPath::kReduced;
      break;
    case v1::SOLVER_PATH_DENSE:
      *solver = SolverPath::kDense;
      break;
    default:
      return Invalid("spec.solver", absl::StrCat("unknown value ", spec.solver()));
  }
  if (spec.has_sdp_epsilon()) {
    if (!(spec.sdp_epsilon() >= 0.0) || !std::isfinite(spec.sdp_epsilon())) {
      return Invalid("spec.sdp_epsilon", absl::StrCat(spec.sdp_epsilon(), " must be >= 0"));
    }
    selection->sdp.epsilon = spec.sdp_epsilon();
  }
  switch (spec.eco_r_mode()) {
    case v1::ECO_R_MODE_UNSPECIFIED:
    case v1::ECO_R_MODE_MODEL_FREE:
      eco_r->mode = EcoRMode::kModelFree;
      break;
    case v1::ECO_R_MODE_MODEL_BASED:
      eco_r->mode = EcoRMode::kModelBased;
      break;
    default:
      return Invalid("spec.eco_r_mode", absl::StrCat("unknown value ", spec.eco_r_mode()));
  }
  switch (spec.criterion()) {
    case v1::CRITERION_UNSPECIFIED:
    case v1::CRITERION_TR_PROJ:
      selection->criterion = Criterion::kTraceProjection;
      break;
    case v1::CRITERION_TR_HEU:
      selection->criterion = Criterion::kTraceHeuristic;
      break;
    case v1::CRITERION_TR_OPT:
      selection->criterion = Criterion::kTraceOpt;
      break;
    case v1::CRITERION_ME_OPT:
      selection->criterion = Criterion::kMaxEigenvalueOpt;
      break;
    default:
      return Invalid("spec.criterion", absl::StrCat("unknown value ", spec.criterion()));
  }
  if (spec.eco_q_tolerance() != 0.0) {
    if (!(spec.eco_q_tolerance() > 0.0 && spec.eco_q_tolerance() < 1.0)) {
      return Invalid("spec.eco_q_tolerance",
                     absl::StrCat(spec.eco_q_tolerance(), " is outside (0, 1) (0 = default)"));
    }
    eco_q->relative_tolerance = spec.eco_q_tolerance();
  }
  if (spec.eco_r_tolerance() != 0.0) {
    if (!(spec.eco_r_tolerance() > 0.0 && spec.eco_r_tolerance() < 1.0)) {
      return Invalid("spec.eco_r_tolerance",
                     absl::StrCat(spec.eco_r_tolerance(), " is outside (0, 1) (0 = default)"));
    }
    eco_r->relative_tolerance = spec.eco_r_tolerance();
  }
  if (spec.has_definiteness_ratio()) {
    if (!(spec.definiteness_ratio() >= 0.0 && spec.definiteness_ratio() <= 1.0)) {
      return Invalid("spec.definiteness_ratio",
                     absl::StrCat(spec.definiteness_ratio(), " is outside [0, 1]"));
    }
    selection->definiteness_ratio = spec.definiteness_ratio();
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<CrIrlOptions> ToFiniteOptions(const v1::JobSpec& spec,
                                             const v1::DatasetHeader& header) {
  if (!header.has_finite()) {
    return Invalid("spec.dataset_id", "the dataset is not finite");
  }
  const v1::FiniteDomain& d = header.finite();
  CrIrlOptions o;
  switch (spec.policy_case()) {
    case v1::JobSpec::kGaussianLinear:
      return Invalid("spec.policy",
                     "gaussian_linear needs a continuous dataset; use boltzmann for a finite "
                     "dataset");
    case v1::JobSpec::kBoltzmann:
      o.eps = spec.boltzmann().eps();
      if (!(o.eps >= 0.0 && o.eps < 1.0)) {
        return Invalid("spec.boltzmann.eps", absl::StrCat(o.eps, " is outside [0, 1)"));
      }
      break;
    default:
      break;  // unset: eps-Boltzmann with eps = 0
  }
  if (spec.has_knn()) {
    return Invalid("spec.knn", "k-NN reward options only apply to continuous datasets");
  }
  if (spec.theta_size() > 0) {
    const int64_t num_features =
        d.state_features_size() > 0 ? d.state_features(0).values_size() : d.num_states();
    const int64_t num_params = int64_t{d.num_actions()} * num_features;
    if (spec.theta_size() != num_params) {
      return Invalid("spec.theta",
                     absl::StrCat("size ", spec.theta_size(), " but the policy has ", num_params,
                                  " parameters (", d.num_actions(), " actions x ",
                                  num_features, " features)"));
    }
    Vector theta(spec.theta_size());
    for (int i = 0; i < spec.theta_size(); ++i) {
      if (!std::isfinite(spec.theta(i))) {
        return Invalid(absl::StrCat("spec.theta[", i, "]"),
                       absl::StrCat(spec.theta(i), " is not finite"));
      }
      theta(i) = spec.theta(i);
    }
    o.theta = std::move(theta);
  }
  if (spec.has_bc_l2()) {
    if (!(spec.bc_l2() >= 0.0) || !std::isfinite(spec.bc_l2())) {
      return Invalid("spec.bc_l2", absl::StrCat(spec.bc_l2(), " must be finite and >= 0"));
    }
    o.bc.l2 = spec.bc_l2();
  }
  CRIRL_RETURN_IF_ERROR(ApplySharedOptions(spec, &o.eco_q, &o.eco_r, &o.selection, &o.solver));
  if (spec.has_unvisited_penalty()) {
    if (!std::isfinite(spec.unvisited_penalty())) {
      return Invalid("spec.unvisited_penalty",
                     absl::StrCat(spec.unvisited_penalty(), " is not finite"));
    }
    o.completion.unvisited_penalty = spec.unvisited_penalty();
  }
  o.completion.absorbing_state = AbsorbingState(d);
  // Backstops for anything the checks above did not name (a core option
  // added later): still InvalidArgument, under the spec.
  if (absl::Status st = o.Validate(); !st.ok()) {
    return Invalid("spec", std::string(st.message()));
  }
  if (absl::Status st = o.completion.Validate(d.num_states()); !st.ok()) {
    return Invalid("header.finite", std::string(st.message()));
  }
  return o;
}

// ------------------------------------------------------------------ results

namespace {

void FillDiagnostics(const CrIrlSummary& s, v1::Diagnostics* g) {
  g->set_num_pairs(s.num_pairs);
  g->set_policy_rank(s.eco_q.policy_rank);
  g->set_rank_bound(s.eco_q.rank_bound);
  g->set_eco_q_dimension(s.eco_q.dimension);
  g->set_eco_r_dimension(s.eco_r.dimension);
  for (Eigen::Index i = 0; i < s.eco_q.singular_values.size(); ++i) {
    g->add_singular_values(s.eco_q.singular_values(i));
  }
  g->set_kept(s.selection.kept);
  g->set_flipped(s.selection.flipped);
  g->set_dropped(s.selection.dropped);
  g->set_hessian_trace(s.reward_hessian_trace);
  for (Eigen::Index i = 0; i < s.reward_hessian_eigenvalues.size(); ++i) {
    g->add_hessian_eigenvalues(s.reward_hessian_eigenvalues(i));
  }
  g->set_first_order_residual(s.first_order_residual);
  g->set_gradient_estimate_norm(s.gradient_estimate_norm);
  for (const auto& [phase, seconds] : s.seconds) (*g->mutable_seconds())[phase] = seconds;
  g->set_summary_json(io::SummaryToJson(s).dump());
  g->set_solver(std::string(SolverPathName(s.solver)));
  g->set_hessian_subspace_dimension(s.selection.subspace_dimension);
}

}  // namespace

v1::store::StoredResult ToStoredResult(const std::string& job_id, const CrIrlResult& result) {
  const CrIrlSummary& s = result.summary;
  v1::store::StoredResult out;
  v1::ResultHeader* h = out.mutable_header();
  h->set_job_id(job_id);
  FillDiagnostics(s, h->mutable_diagnostics());

  for (Eigen::Index i = 0; i < result.theta.size(); ++i) h->add_theta(result.theta(i));
  const size_t num_pairs = std::min({result.pair_state.size(), result.pair_action.size(),
                                     static_cast<size_t>(result.reward.size())});
  for (size_t j = 0; j < num_pairs; ++j) {
    v1::VisitedReward* v = h->add_visited_rewards();
    v->set_state(result.pair_state[j]);
    v->set_action(result.pair_action[j]);
    v->set_reward(result.reward(static_cast<Eigen::Index>(j)));
  }
  if (result.table.has_value()) {
    const Matrix& t = *result.table;
    h->set_num_states(static_cast<int32_t>(t.rows()));
    h->set_num_actions(static_cast<int32_t>(t.cols()));
    out.mutable_table()->Reserve(static_cast<int>(t.rows()));
    for (Eigen::Index r = 0; r < t.rows(); ++r) {
      v1::FeatureRow* row = out.add_table();
      row->mutable_values()->Reserve(static_cast<int>(t.cols()));
      for (Eigen::Index a = 0; a < t.cols(); ++a) row->add_values(t(r, a));
    }
  } else {
    h->set_num_states(s.num_states);
    h->set_num_actions(s.num_actions);
  }
  return out;
}

absl::StatusOr<Vector> EvaluateFinite(const v1::store::StoredResult& result,
                                      const v1::EvaluateRewardRequest& request) {
  if (request.query_states_size() > 0 || request.query_actions_size() > 0) {
    return Invalid(request.query_states_size() > 0 ? "query_states" : "query_actions",
                   "the reward is finite; pass states and actions");
  }
  if (request.states_size() != request.actions_size()) {
    return Invalid("actions", absl::StrCat(request.actions_size(), " values but states has ",
                                           request.states_size()));
  }
  const int32_t num_states = result.header().num_states();
  const int32_t num_actions = result.header().num_actions();
  if (result.table_size() != num_states || num_states == 0) {
    return absl::FailedPreconditionError("the result has no finite reward table");
  }
  Vector out(request.states_size());
  for (int i = 0; i < request.states_size(); ++i) {
    const int32_t s = request.states(i);
    const int32_t a = request.actions(i);
    if (s < 0 || s >= num_states) {
      return Invalid(absl::StrCat("states[", i, "]"),
                     absl::StrCat(s, " is out of range ", Range(0, num_states)));
    }
    if (a < 0 || a >= num_actions) {
      return Invalid(absl::StrCat("actions[", i, "]"),
                     absl::StrCat(a, " is out of range ", Range(0, num_actions)));
    }
    const v1::FeatureRow& row = result.table(s);
    if (a >= row.values_size()) {
      return absl::DataLossError(absl::StrCat("stored reward table row ", s, " has ",
                                              row.values_size(), " values, expected ",
                                              num_actions));
    }
    out(i) = row.values(a);
  }
  return out;
}

// ------------------------------------------------------------ continuous

namespace {

KnnRewardOptions ToKnnOptions(const v1::KnnRewardSpec& k) {
  KnnRewardOptions o;
  if (k.neighbors() != 0) o.num_neighbors = k.neighbors();
  if (k.state_bandwidth() != 0.0) o.state_bandwidth = k.state_bandwidth();
  if (k.action_bandwidth() != 0.0) o.action_bandwidth = k.action_bandwidth();
  o.penalty.enabled = k.penalize();
  if (k.alpha() != 0.0) o.penalty.alpha = k.alpha();
  if (k.penalty_neighbors() != 0) o.penalty.num_neighbors = k.penalty_neighbors();
  if (k.penalty_bandwidth() != 0.0) o.penalty.bandwidth = k.penalty_bandwidth();
  return o;
}

v1::KnnRewardSpec FromKnnOptions(const KnnRewardOptions& o) {
  v1::KnnRewardSpec k;
  k.set_neighbors(o.num_neighbors);
  k.set_state_bandwidth(o.state_bandwidth);
  k.set_action_bandwidth(o.action_bandwidth);
  k.set_penalize(o.penalty.enabled);
  k.set_alpha(o.penalty.alpha);
  k.set_penalty_neighbors(o.penalty.num_neighbors);
  k.set_penalty_bandwidth(o.penalty.bandwidth);
  return k;
}

}  // namespace

absl::StatusOr<ContinuousCrIrlOptions> ToContinuousOptions(const v1::JobSpec& spec,
                                                           const v1::DatasetHeader& header) {
  if (!header.has_continuous()) {
    return Invalid("spec.dataset_id", "the dataset is not continuous");
  }
  const v1::ContinuousDomain& d = header.continuous();
  ContinuousCrIrlOptions o;
  if (spec.policy_case() == v1::JobSpec::kBoltzmann) {
    return Invalid("spec.policy",
                   "boltzmann needs a finite dataset; use gaussian_linear for a continuous one");
  }
  const v1::GaussianLinearPolicySpec& g = spec.gaussian_linear();
  if (g.sigma_size() != 0 && g.sigma_size() != d.action_dim()) {
    return Invalid("spec.gaussian_linear.sigma",
                   absl::StrCat(g.sigma_size(), " values, expected action_dim = ", d.action_dim(),
                                " (or none for 1)"));
  }
  o.covariance = Matrix::Identity(d.action_dim(), d.action_dim());
  for (int i = 0; i < g.sigma_size(); ++i) {
    if (!(g.sigma(i) > 0.0) || !std::isfinite(g.sigma(i))) {
      return Invalid(absl::StrCat("spec.gaussian_linear.sigma[", i, "]"),
                     absl::StrCat(g.sigma(i), " must be finite and > 0"));
    }
    o.covariance(i, i) = g.sigma(i) * g.sigma(i);
  }
  o.gain = g.diagonal() ? GainStructure::kDiagonal : GainStructure::kFull;
  if (spec.theta_size() > 0) {
    Vector theta(spec.theta_size());
    for (int i = 0; i < spec.theta_size(); ++i) {
      if (!std::isfinite(spec.theta(i))) {
        return Invalid(absl::StrCat("spec.theta[", i, "]"),
                       absl::StrCat(spec.theta(i), " is not finite"));
      }
      theta(i) = spec.theta(i);
    }
    const int64_t expected = g.diagonal() ? std::min(d.state_dim(), d.action_dim())
                                          : int64_t{d.state_dim()} * d.action_dim();
    if (theta.size() != expected) {
      return Invalid("spec.theta", absl::StrCat("size ", theta.size(), " but the policy has ",
                                                expected, " parameters"));
    }
    o.theta = std::move(theta);
  }
  if (spec.has_bc_l2()) {
    if (!(spec.bc_l2() >= 0.0) || !std::isfinite(spec.bc_l2())) {
      return Invalid("spec.bc_l2", absl::StrCat(spec.bc_l2(), " must be finite and >= 0"));
    }
    o.bc_ridge = spec.bc_l2();
  }
  if (spec.has_unvisited_penalty()) {
    return Invalid("spec.unvisited_penalty",
                   "only applies to finite datasets; continuous rewards use knn.penalize");
  }
  CRIRL_RETURN_IF_ERROR(ApplySharedOptions(spec, &o.eco_q, &o.eco_r, &o.selection, &o.solver));
  if (o.eco_r.mode != EcoRMode::kModelFree) {
    return Invalid("spec.eco_r_mode", "continuous datasets support model-free ECO-R only");
  }
  o.knn = ToKnnOptions(spec.knn());
  if (absl::Status st = o.knn.Validate(); !st.ok()) {
    return Invalid("spec.knn", std::string(st.message()));
  }
  if (absl::Status st = o.Validate(); !st.ok()) {
    return Invalid("spec", std::string(st.message()));
  }
  return o;
}

v1::store::StoredResult ToStoredResult(const std::string& job_id,
                                       const ContinuousCrIrlResult& result) {
  v1::store::StoredResult out;
  v1::ResultHeader* h = out.mutable_header();
  h->set_job_id(job_id);
  FillDiagnostics(result.summary, h->mutable_diagnostics());
  for (Eigen::Index i = 0; i < result.theta.size(); ++i) h->add_theta(result.theta(i));
  if (result.model.has_value()) {
    const KnnRewardModel& m = *result.model;
    v1::ContinuousRewardModel* c = h->mutable_continuous_model();
    c->set_state_dim(m.state_dim());
    c->set_action_dim(m.action_dim());
    for (Eigen::Index r = 0; r < m.support_states().rows(); ++r) {
      for (Eigen::Index q = 0; q < m.support_states().cols(); ++q)
        c->add_support_states(m.support_states()(r, q));
      for (Eigen::Index q = 0; q < m.support_actions().cols(); ++q)
        c->add_support_actions(m.support_actions()(r, q));
      c->add_values(m.rewards()(r));
    }
    *c->mutable_knn() = FromKnnOptions(m.options());
  }
  return out;
}

absl::StatusOr<KnnRewardModel> ToKnnRewardModel(const v1::ContinuousRewardModel& c) {
  const int64_t n = c.values_size();
  if (c.state_dim() <= 0 || c.action_dim() <= 0 || n == 0 ||
      c.support_states_size() != n * c.state_dim() ||
      c.support_actions_size() != n * c.action_dim()) {
    return absl::DataLossError("stored continuous reward model has inconsistent sizes");
  }
  Matrix states(n, c.state_dim());
  Matrix actions(n, c.action_dim());
  Vector values(n);
  for (int64_t r = 0; r < n; ++r) {
    for (int q = 0; q < c.state_dim(); ++q) states(r, q) = c.support_states(r * c.state_dim() + q);
    for (int q = 0; q < c.action_dim(); ++q)
      actions(r, q) = c.support_actions(r * c.action_dim() + q);
    values(r) = c.values(r);
  }
  auto model = KnnRewardModel::Create(std::move(states), std::move(actions), std::move(values),
                                      ToKnnOptions(c.knn()));
  if (!model.ok()) {
    return absl::DataLossError(absl::StrCat("stored continuous reward model: ",
                                            model.status().message()));
  }
  return model;
}

absl::StatusOr<Vector> EvaluateContinuous(const v1::store::StoredResult& result,
                                          const v1::EvaluateRewardRequest& request) {
  if (!result.header().has_continuous_model()) {
    return absl::FailedPreconditionError("the result has no continuous reward model");
  }
  if (request.states_size() > 0 || request.actions_size() > 0) {
    return Invalid(request.states_size() > 0 ? "states" : "actions",
                   "the reward is continuous; pass query_states and query_actions");
  }
  const v1::ContinuousRewardModel& c = result.header().continuous_model();
  if (request.query_states_size() % c.state_dim() != 0) {
    return Invalid("query_states", absl::StrCat(request.query_states_size(),
                                                " values is not a multiple of state_dim = ",
                                                c.state_dim()));
  }
  const int64_t m = request.query_states_size() / c.state_dim();
  if (request.query_actions_size() != m * c.action_dim()) {
    return Invalid("query_actions",
                   absl::StrCat(request.query_actions_size(), " values, expected ", m, " x ",
                                c.action_dim(), " for ", m, " query states"));
  }
  Matrix states(m, c.state_dim());
  Matrix actions(m, c.action_dim());
  for (int64_t r = 0; r < m; ++r) {
    for (int q = 0; q < c.state_dim(); ++q) states(r, q) = request.query_states(r * c.state_dim() + q);
    for (int q = 0; q < c.action_dim(); ++q)
      actions(r, q) = request.query_actions(r * c.action_dim() + q);
  }
  CRIRL_ASSIGN_OR_RETURN(KnnRewardModel model, ToKnnRewardModel(c));
  absl::StatusOr<Vector> values = model.Evaluate(states, actions);
  if (!values.ok() && absl::IsInvalidArgument(values.status())) {
    return Invalid("query", std::string(values.status().message()));
  }
  return values;
}

}  // namespace crirl::convert
