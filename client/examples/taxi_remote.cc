// Example: CR-IRL on Taxi through a crirl_server.
//
//   taxi_remote [SERVER] [EPISODES]     (defaults localhost:50051, 100)
//
// Samples expert episodes with the core's Taxi expert (thesis 5.2), uploads
// them with the Taxi policy features, runs a job remotely, follows its
// progress, and prints the summary and a few entries of the recovered reward.
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <string>
#include <vector>

#include "client/examples/failure.h"
#include "client/lib/client.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/finite_mdp.h"

namespace {
constexpr crirl::examples::Failure Fail("taxi_remote");
}  // namespace

int main(int argc, char** argv) {
  const std::string server = argc > 1 ? argv[1] : "localhost:50051";
  const int episodes = argc > 2 ? std::atoi(argv[2]) : 100;

  auto expert = crirl::taxi::MakeExpert();
  if (!expert.ok()) return Fail("expert", expert.status());
  crirl::SamplingOptions sampling;
  sampling.num_episodes = episodes;
  sampling.horizon = crirl::taxi::kHorizon;
  sampling.seed = 7;
  auto data = crirl::SampleEpisodes(expert->mdp, expert->policy, sampling);
  if (!data.ok()) return Fail("sampling", data.status());
  std::printf("sampled %d Taxi episodes (%lld steps), expert return %.3f\n", episodes,
              static_cast<long long>(data->NumSteps()), expert->expert_return);

  auto client = crirl::client::Client::Connect(server);
  if (!client.ok()) return Fail("connect", client.status());

  crirl::client::UploadOptions upload;
  upload.features = &expert->features;
  upload.absorbing_state = crirl::taxi::kAbsorbingState;
  upload.metadata = {{"domain", "taxi"}, {"source", "taxi_remote example"}};
  auto dataset = (*client)->UploadFinite(*data, upload);
  if (!dataset.ok()) return Fail("upload", dataset.status());
  std::printf("dataset %s (%s)\n", dataset->dataset.dataset_id().c_str(),
              dataset->created ? "created" : "already stored");

  crirl::v1::JobSpec spec;
  spec.set_dataset_id(dataset->dataset.dataset_id());
  spec.mutable_boltzmann()->set_eps(0.0);
  spec.set_criterion(crirl::v1::CRITERION_TR_PROJ);
  (*spec.mutable_labels())["example"] = "taxi_remote";
  auto job = (*client)->Submit(spec);
  if (!job.ok()) return Fail("submit", job.status());
  std::printf("job %s queued\n", job->job_id().c_str());

  absl::Status watched = (*client)->Watch(job->job_id(), [](const crirl::v1::JobEvent& e) {
    std::printf("  [%3.0f%%] %s %s %s\n", 100.0 * e.progress(),
                crirl::v1::JobState_Name(e.state()).c_str(), e.phase().c_str(),
                e.message().c_str());
    return true;
  });
  if (!watched.ok()) return Fail("watch", watched);
  auto final_job = (*client)->GetJob(job->job_id());
  if (!final_job.ok()) return Fail("job", final_job.status());
  if (final_job->state() != crirl::v1::JOB_STATE_SUCCEEDED) {
    std::fprintf(stderr, "taxi_remote: job ended %s: %s\n",
                 crirl::v1::JobState_Name(final_job->state()).c_str(),
                 final_job->error().message().c_str());
    return 1;
  }

  auto result = (*client)->GetResult(job->job_id());
  if (!result.ok()) return Fail("result", result.status());
  const crirl::v1::Diagnostics& d = result->header.diagnostics();
  std::printf(
      "summary: |D| = %d pairs, policy rank %d (bound %d), ECO-Q dim %d, ECO-R dim %d,\n"
      "         reward Hessian trace %.4g, first-order residual %.3g\n",
      d.num_pairs(), d.policy_rank(), d.rank_bound(), d.eco_q_dimension(), d.eco_r_dimension(),
      d.hessian_trace(), d.first_order_residual());
  std::printf("reward table %d x %d; a few visited pairs:\n",
              static_cast<int>(result->table.rows()), static_cast<int>(result->table.cols()));
  const int shown = std::min(5, result->header.visited_rewards_size());
  for (int i = 0; i < shown; ++i) {
    const crirl::v1::VisitedReward& v = result->header.visited_rewards(i);
    std::printf("  R(s=%d, a=%d) = %+.6f\n", v.state(), v.action(), v.reward());
  }
  // The same entries through EvaluateReward (no table download needed).
  std::vector<int32_t> states, actions;
  for (int i = 0; i < shown; ++i) {
    states.push_back(result->header.visited_rewards(i).state());
    actions.push_back(result->header.visited_rewards(i).action());
  }
  auto rewards = (*client)->EvaluateFinite(job->job_id(), states, actions);
  if (!rewards.ok()) return Fail("evaluate", rewards.status());
  for (int i = 0; i < shown; ++i) {
    std::printf("  EvaluateReward(%d, %d) = %+.6f\n", states[i], actions[i], (*rewards)(i));
  }
  return 0;
}
