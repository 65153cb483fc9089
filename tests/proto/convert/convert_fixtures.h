// Fixtures of the proto/convert tests (content_id, dataset_builder, dataset,
// job_spec, stored_result): small wire headers and chunks, content built
// through DatasetBuilder, Taxi expert data (thesis 5.2) and chunk-error
// tables. Header-only, in crirl::convert (no name of the library's), so the
// tests read them unqualified.
#ifndef CRIRL_TESTS_PROTO_CONVERT_CONVERT_FIXTURES_H_
#define CRIRL_TESTS_PROTO_CONVERT_CONVERT_FIXTURES_H_

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "crirl/v1/crirl.pb.h"
#include "gtest/gtest.h"
#include "proto/convert/dataset_builder.h"
#include "tests/support/dataset_headers.h"
#include "tests/support/status_matchers.h"
#include "tests/support/taxi_fixture.h"

namespace crirl::convert {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline v1::DatasetHeader SmallFiniteHeader() {
  v1::DatasetHeader h = testutil::FiniteHeader(4, 2);
  h.set_horizon(10);
  return h;
}

inline v1::DatasetHeader SmallContinuousHeader() {
  return testutil::ContinuousHeader(2, 1, 0.95);
}

inline v1::FiniteStep* AddStep(v1::StepChunk* chunk, int64_t episode, int32_t t, int32_t state,
                        int32_t action, bool done = false) {
  v1::FiniteStep* s = chunk->add_finite_steps();
  s->set_episode(episode);
  s->set_t(t);
  s->set_state(state);
  s->set_action(action);
  s->set_done(done);
  return s;
}

inline v1::ContinuousStep* AddContinuousStep(v1::StepChunk* chunk, int64_t episode, int32_t t,
                                      std::vector<double> state, std::vector<double> action) {
  v1::ContinuousStep* s = chunk->add_continuous_steps();
  s->set_episode(episode);
  s->set_t(t);
  for (double v : state) s->add_state(v);
  for (double v : action) s->add_action(v);
  return s;
}

// Two episodes of the small finite domain: ids 7 (3 steps, done) and 3.
inline v1::StepChunk SmallChunk() {
  v1::StepChunk c;
  AddStep(&c, 7, 0, 0, 1);
  AddStep(&c, 7, 1, 1, 0);
  AddStep(&c, 7, 2, 2, 1, /*done=*/true);
  AddStep(&c, 3, 0, 3, 0);
  AddStep(&c, 3, 1, 0, 0);
  return c;
}

// Builds content from `header` and `chunks`, failing the test on errors.
inline v1::store::DatasetContent Build(const v1::DatasetHeader& header,
                                const std::vector<v1::StepChunk>& chunks,
                                v1::DatasetInfo* info) {
  auto builder = DatasetBuilder::Create(header);
  EXPECT_TRUE(builder.ok()) << builder.status();
  for (const v1::StepChunk& c : chunks) {
    absl::Status st = builder->Add(c);
    EXPECT_TRUE(st.ok()) << st;
  }
  auto content = builder->Finish(info);
  EXPECT_TRUE(content.ok()) << content.status();
  return *content;
}

inline std::string IdOf(const v1::DatasetHeader& header, const std::vector<v1::StepChunk>& chunks) {
  v1::DatasetInfo info;
  Build(header, chunks, &info);
  return info.dataset_id();
}

// Taxi (thesis 5.2): expert episodes and the header with the policy features.
struct TaxiData {
  FiniteDataset dataset;
  v1::DatasetHeader header;
  std::vector<v1::StepChunk> chunks;  // 100 steps per chunk
};

inline const TaxiData& Taxi() {
  static const TaxiData* data = [] {
    auto* d = new TaxiData();
    // 100 episodes: 30 eps = 0 episodes leave no ECO-R direction on the
    // thesis's 240 parameters (the policy rank fills |D|).
    d->dataset = testutil::SampleTaxi(100, 2718);
    d->header = testutil::TaxiHeader({{"env", "taxi"}});
    d->chunks = testutil::ToChunks(d->dataset, /*rewards=*/true, testutil::Chunking::kEvery100Steps);
    return d;
  }();
  return *data;
}

// First Add error of a builder on `header` fed `chunk`.
inline absl::Status AddError(const v1::DatasetHeader& header, const v1::StepChunk& chunk) {
  auto builder = DatasetBuilder::Create(header);
  if (!builder.ok()) return builder.status();
  return builder->Add(chunk);
}

// A chunk that a fresh builder of the header must refuse, naming `part`:
// `fill` adds its steps.
struct BadChunk {
  const char* part;
  std::function<void(v1::StepChunk*)> fill;
};

inline void ExpectChunksInvalid(const v1::DatasetHeader& header, std::initializer_list<BadChunk> cases) {
  for (const BadChunk& c : cases) {
    v1::StepChunk chunk;
    c.fill(&chunk);
    testutil::ExpectInvalid(AddError(header, chunk), c.part);
  }
}

// The small continuous header with other dimensions.
inline v1::DatasetHeader SmallContinuousHeader(int32_t state_dim, int32_t action_dim) {
  v1::DatasetHeader h = SmallContinuousHeader();
  h.mutable_continuous()->set_state_dim(state_dim);
  h.mutable_continuous()->set_action_dim(action_dim);
  return h;
}

}  // namespace crirl::convert

#endif  // CRIRL_TESTS_PROTO_CONVERT_CONVERT_FIXTURES_H_
