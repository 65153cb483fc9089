// Fixtures shared by the JobStore tests (SQLite-specific, contract tests
// on both stores): real Taxi demonstrations, small datasets, jobs, events.
#ifndef CRIRL_TESTS_SERVER_JOBS_STORE_TEST_UTIL_H_
#define CRIRL_TESTS_SERVER_JOBS_STORE_TEST_UTIL_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "proto/convert/content_id.h"
#include "server/jobs/job_store.h"
#include "tests/support/dataset_headers.h"
#include "tests/support/taxi_fixture.h"

namespace crirl::jobs::store_test {

// Real Taxi demonstrations (thesis 5.2) as a canonical DatasetContent.
struct TaxiContent {
  v1::DatasetInfo info;
  v1::store::DatasetContent content;
};

inline const TaxiContent& Taxi() {
  static const TaxiContent* taxi = [] {
    testutil::BuiltDataset built = testutil::BuildContent(
        testutil::TaxiHeader(), testutil::ToChunks(testutil::SampleTaxi(20, 99), /*rewards=*/true,
                                                   testutil::Chunking::kOneChunk));
    return new TaxiContent{std::move(built.info), std::move(built.content)};
  }();
  return *taxi;
}

inline v1::DatasetInfo SmallDataset(const std::string& id, v1::store::DatasetContent* content) {
  v1::DatasetInfo info;
  info.set_dataset_id(id);
  *info.mutable_header() = testutil::FiniteHeader(3, 2);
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
