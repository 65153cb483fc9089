// Example: continuous CR-IRL through a crirl_server (the `crirl` CLI
// uploads finite trajectories only).
//
//   continuous_remote SERVER lqg|car [EPISODES] [NOISE] [SEED]
//
// lqg: 1D LQG (Table 5.1) expert a ~ N(k* s, NOISE) (default NOISE =
// sigma^2 = 0.01, 20 episodes), policy model sigma = sqrt(NOISE), penalised
// kNN extension. car: eps-noisy grid-DP Car on the Hill expert (NOISE = eps,
// default 0.1; 101^2 grid), policy model sigma = 1. Uploads the episodes,
// submits a job, waits for it and prints "job ID SUCCEEDED" (exit 0), or the
// error (exit 1).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "client/examples/failure.h"
#include "client/lib/client.h"
#include "core/envs/car_on_hill.h"
#include "core/envs/lqg.h"

namespace {
constexpr crirl::examples::Failure Fail("continuous_remote");
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: continuous_remote SERVER lqg|car [EPISODES] [NOISE] [SEED]\n");
    return 2;
  }
  const std::string server = argv[1], domain = argv[2];
  const int episodes = argc > 3 ? std::atoi(argv[3]) : 20;
  const uint64_t seed = argc > 5 ? std::strtoull(argv[5], nullptr, 10) : 1;
  crirl::ContinuousDataset data;
  crirl::v1::JobSpec spec;
  if (domain == "lqg") {
    const double sigma2 = argc > 4 ? std::atof(argv[4]) : 0.01;
    const crirl::lqg::LqgSpec lqg = crirl::lqg::Spec1D();
    auto k = crirl::lqg::OptimalGain(lqg);
    if (!k.ok()) return Fail("riccati", k.status());
    crirl::lqg::SamplingOptions so;
    so.num_episodes = episodes;
    so.seed = seed;
    auto d = crirl::lqg::SampleEpisodes(lqg, *k, crirl::Matrix::Constant(1, 1, sigma2), so);
    if (!d.ok()) return Fail("sampling", d.status());
    data = std::move(*d);
    spec.mutable_gaussian_linear()->add_sigma(std::sqrt(sigma2));
    spec.mutable_knn()->set_penalize(true);
  } else if (domain == "car") {
    const double eps = argc > 4 ? std::atof(argv[4]) : 0.1;
    crirl::car_on_hill::ExpertOptions eo;
    eo.num_positions = eo.num_velocities = 101;
    auto expert = crirl::car_on_hill::DpExpert::Solve(crirl::car_on_hill::CarOnHillSpec{}, eo);
    if (!expert.ok()) return Fail("expert", expert.status());
    crirl::car_on_hill::SamplingOptions so;
    so.num_episodes = episodes;
    so.seed = seed;
    auto d = crirl::car_on_hill::SampleEpisodes(*expert, eps, so);
    if (!d.ok()) return Fail("sampling", d.status());
    data = std::move(*d);
    spec.mutable_gaussian_linear()->add_sigma(1.0);
  } else {
    std::fprintf(stderr, "continuous_remote: unknown domain %s (lqg or car)\n", domain.c_str());
    return 2;
  }
  auto client = crirl::client::Client::Connect(server);
  if (!client.ok()) return Fail("connect", client.status());
  crirl::client::UploadOptions upload;
  upload.metadata = {{"domain", domain}, {"source", "continuous_remote example"}};
  auto dataset = (*client)->UploadContinuous(data, upload);
  if (!dataset.ok()) return Fail("upload", dataset.status());
  spec.set_dataset_id(dataset->dataset.dataset_id());
  spec.set_criterion(crirl::v1::CRITERION_TR_PROJ);
  auto job = (*client)->Submit(spec);
  if (!job.ok()) return Fail("submit", job.status());
  absl::Status watched =
      (*client)->Watch(job->job_id(), [](const crirl::v1::JobEvent&) { return true; });
  if (!watched.ok()) return Fail("watch", watched);
  auto final_job = (*client)->GetJob(job->job_id());
  if (!final_job.ok()) return Fail("job", final_job.status());
  if (final_job->state() != crirl::v1::JOB_STATE_SUCCEEDED) {
    std::fprintf(stderr, "continuous_remote: job %s ended %s: %s\n", job->job_id().c_str(),
                 crirl::v1::JobState_Name(final_job->state()).c_str(),
                 final_job->error().message().c_str());
    return 1;
  }
  std::printf("job %s SUCCEEDED\n", job->job_id().c_str());
  return 0;
}
