// Fixtures shared by the JobStore tests (SQLite-specific, contract tests
// on both stores): real Taxi demonstrations, small datasets, jobs, events.
#ifndef CRIRL_TESTS_SERVER_JOBS_STORE_TEST_UTIL_H_
#define CRIRL_TESTS_SERVER_JOBS_STORE_TEST_UTIL_H_

#include <cstdint>
#include <string>
#include <vector>

#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite_mdp.h"
#include "gtest/gtest.h"
#include "proto/convert/content_id.h"
#include "proto/convert/dataset_builder.h"
#include "server/jobs/job_store.h"

namespace crirl::jobs::store_test {

// Real Taxi demonstrations (thesis 5.2) as a canonical DatasetContent.
struct TaxiContent {
  v1::DatasetInfo info;
  v1::store::DatasetContent content;
};

inline const TaxiContent& Taxi() {
  static const TaxiContent* taxi = [] {
    auto* t = new TaxiContent();
    auto expert = taxi::MakeExpert({});
    EXPECT_TRUE(expert.ok()) << expert.status();
    SamplingOptions so;
    so.num_episodes = 20;
    so.horizon = taxi::kHorizon;
    so.seed = 99;
    auto dataset = SampleEpisodes(expert->mdp, expert->policy, so);
    EXPECT_TRUE(dataset.ok()) << dataset.status();
    v1::DatasetHeader header;
    header.mutable_finite()->set_num_states(taxi::kNumStates);
    header.mutable_finite()->set_num_actions(taxi::kNumActions);
    header.mutable_finite()->set_absorbing_state(taxi::kAbsorbingState);
    const Matrix features = taxi::Features();
    for (Eigen::Index s = 0; s < features.rows(); ++s) {
      v1::FeatureRow* row = header.mutable_finite()->add_state_features();
      for (Eigen::Index k = 0; k < features.cols(); ++k) row->add_values(features(s, k));
    }
    header.set_gamma(taxi::kGamma);
    header.set_horizon(taxi::kHorizon);
    auto builder = convert::DatasetBuilder::Create(header);
    EXPECT_TRUE(builder.ok()) << builder.status();
    v1::StepChunk chunk;
    for (size_t e = 0; e < dataset->episodes.size(); ++e) {
      const Episode& ep = dataset->episodes[e];
      for (size_t i = 0; i < ep.steps.size(); ++i) {
        v1::FiniteStep* s = chunk.add_finite_steps();
        s->set_episode(static_cast<int64_t>(e));
        s->set_t(static_cast<int32_t>(i));
        s->set_state(ep.steps[i].state);
        s->set_action(ep.steps[i].action);
        s->set_reward(ep.steps[i].reward);
        s->set_done(ep.terminated && i + 1 == ep.steps.size());
      }
    }
    EXPECT_TRUE(builder->Add(chunk).ok());
    auto content = builder->Finish(&t->info);
    EXPECT_TRUE(content.ok()) << content.status();
    t->content = *std::move(content);
    return t;
  }();
  return *taxi;
}

inline v1::DatasetInfo SmallDataset(const std::string& id, v1::store::DatasetContent* content) {
  v1::DatasetInfo info;
  info.set_dataset_id(id);
  info.mutable_header()->mutable_finite()->set_num_states(3);
  info.mutable_header()->mutable_finite()->set_num_actions(2);
  info.mutable_header()->set_gamma(0.9);
  info.set_num_steps(1);
  info.set_num_episodes(1);
  *content->mutable_header() = info.header();
  v1::FiniteStep* s = content->add_finite_steps();
  s->set_state(1);
  s->set_action(1);
  return info;
}

inline v1::Job MakeJob(const std::string& id, const std::string& dataset_id, v1::JobState state,
                const std::string& request_id = "") {
  v1::Job job;
  job.set_job_id(id);
  job.set_request_id(request_id);
  job.mutable_spec()->set_dataset_id(dataset_id);
  job.mutable_spec()->mutable_boltzmann()->set_eps(0.1);
  (*job.mutable_spec()->mutable_labels())["owner"] = "test";
  job.set_state(state);
  return job;
}

inline v1::JobEvent MakeEvent(const std::string& job_id, int64_t sequence, const std::string& phase) {
  v1::JobEvent e;
  e.set_job_id(job_id);
  e.set_sequence(sequence);
  e.set_phase(phase);
  e.set_state(v1::JOB_STATE_RUNNING);
  return e;
}

inline std::string Bytes(const google::protobuf::MessageLite& m) {
  return convert::SerializeDeterministic(m);
}

inline std::vector<std::string> JobIds(const std::vector<v1::Job>& jobs) {
  std::vector<std::string> ids;
  for (const v1::Job& j : jobs) ids.push_back(j.job_id());
  return ids;
}

}  // namespace crirl::jobs::store_test

#endif  // CRIRL_TESTS_SERVER_JOBS_STORE_TEST_UTIL_H_
