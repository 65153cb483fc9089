// DatasetBuilder keeps the content as bytes appended step by step: they must
// be exactly the deterministic serialisation of the canonical message the
// builder used to assemble (header without the integrity fields, steps
// copied with their episodes renumbered 0, 1, ...), so content ids and
// stored bytes do not change. The reference below is that former assembly.
#include "proto/convert/content_id.h"
#include "proto/convert/dataset_builder.h"

#include <cstdint>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/dataset_headers.h"
#include "tests/support/taxi_fixture.h"

namespace crirl::convert {
namespace {

using ::crirl::testutil::StatusIs;

// The content as the builder assembled it before it kept bytes: a message
// with every step copied and renumbered (input assumed valid).
v1::store::DatasetContent ReferenceContent(const v1::DatasetHeader& header,
                                           const std::vector<v1::StepChunk>& chunks) {
  v1::store::DatasetContent content;
  *content.mutable_header() = header;
  content.mutable_header()->clear_expected_sha256();
  content.mutable_header()->clear_expected_num_steps();
  int64_t episodes = 0, last = 0;
  auto renumber = [&](int64_t id) {
    if (episodes == 0 || id != last) {
      ++episodes;
      last = id;
    }
    return episodes - 1;
  };
  for (const v1::StepChunk& chunk : chunks) {
    for (const v1::FiniteStep& step : chunk.finite_steps()) {
      v1::FiniteStep* kept = content.add_finite_steps();
      *kept = step;
      kept->set_episode(renumber(step.episode()));
    }
    for (const v1::ContinuousStep& step : chunk.continuous_steps()) {
      v1::ContinuousStep* kept = content.add_continuous_steps();
      *kept = step;
      kept->set_episode(renumber(step.episode()));
    }
  }
  return content;
}

// Runs the builder in both modes and checks bytes, id and counts against
// the reference.
void ExpectSameAsReference(const v1::DatasetHeader& header,
                           const std::vector<v1::StepChunk>& chunks) {
  const v1::store::DatasetContent reference = ReferenceContent(header, chunks);
  const std::string reference_bytes = SerializeDeterministic(reference);
  absl::StatusOr<std::string> reference_id = ContentId(reference_bytes);
  ASSERT_TRUE(reference_id.ok());

  auto content = DatasetBuilder::Create(header);
  auto id_only = DatasetBuilder::Create(header, DatasetBuilder::Keep::kIdOnly);
  ASSERT_TRUE(content.ok()) << content.status();
  ASSERT_TRUE(id_only.ok()) << id_only.status();
  for (const v1::StepChunk& chunk : chunks) {
    ASSERT_TRUE(content->Add(chunk).ok());
    ASSERT_TRUE(id_only->Add(chunk).ok());
  }
  EXPECT_EQ(content->size_bytes(), static_cast<int64_t>(reference_bytes.size()));
  EXPECT_EQ(id_only->size_bytes(), static_cast<int64_t>(reference_bytes.size()));

  v1::DatasetInfo info, id_info;
  absl::StatusOr<MappedBytes> bytes = content->FinishBytes(&info);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_TRUE(bytes->view() == reference_bytes) << "built " << bytes->size()
                                                << " bytes, reference " << reference_bytes.size();
  EXPECT_EQ(info.dataset_id(), *reference_id);
  EXPECT_EQ(info.size_bytes(), static_cast<int64_t>(reference_bytes.size()));
  EXPECT_EQ(SerializeDeterministic(info.header()), SerializeDeterministic(reference.header()));

  absl::StatusOr<MappedBytes> none = id_only->FinishBytes(&id_info);
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_TRUE(none->empty());
  EXPECT_EQ(id_info.dataset_id(), *reference_id);
  EXPECT_EQ(id_info.num_steps(), info.num_steps());
  EXPECT_EQ(id_info.num_episodes(), info.num_episodes());
  EXPECT_EQ(id_info.size_bytes(), info.size_bytes());
}

v1::DatasetHeader FiniteHeader() {
  v1::DatasetHeader h = testutil::FiniteHeader(5, 3);
  h.set_horizon(7);
  return h;
}

TEST(DatasetBuilderBytes, TaxiUploadInEveryChunkingMatchesTheReference) {
  const FiniteDataset data = testutil::SampleTaxi(40, 5);
  for (bool rewards : {false, true}) {
    for (testutil::Chunking chunking :
         {testutil::Chunking::kOneChunk, testutil::Chunking::kOnePerEpisode,
          testutil::Chunking::kEvery100Steps}) {
      SCOPED_TRACE(testing::Message() << "rewards " << rewards << " chunking "
                                      << static_cast<int>(chunking));
      ExpectSameAsReference(testutil::TaxiHeader({{"source", "test"}, {"a", "1"}}),
                            testutil::ToChunks(data, rewards, chunking));
    }
  }
}

TEST(DatasetBuilderBytes, RenumberedEpisodesMetadataAndIntegrityFields) {
  v1::DatasetHeader h = FiniteHeader();
  for (const char* key : {"zeta", "alpha", "mid", "", "0"}) (*h.mutable_metadata())[key] = key;
  h.set_expected_sha256("sha256:" + std::string(64, '0'));
  h.set_expected_num_steps(5);
  h.mutable_finite()->set_absorbing_state(4);
  v1::StepChunk a, b;
  auto add = [](v1::StepChunk* c, int64_t episode, int32_t t, int32_t state, bool done) {
    v1::FiniteStep* s = c->add_finite_steps();
    s->set_episode(episode);
    s->set_t(t);
    s->set_state(state);
    s->set_action(state % 3);
    s->set_reward(-0.0);  // present even though it is zero
    s->set_done(done);
  };
  add(&a, 900000000000, 0, 1, false);
  add(&a, 900000000000, 1, 2, true);
  add(&a, -3, 0, 0, false);
  add(&b, -3, 1, 4, false);  // the episode continues in the next chunk
  add(&b, 0, 0, 3, true);
  ExpectSameAsReference(h, {a, v1::StepChunk(), b});
}

TEST(DatasetBuilderBytes, ContinuousStepsAndUnknownFieldsAreKeptAsSent) {
  const v1::DatasetHeader h = testutil::ContinuousHeader(2, 1, 1.0);
  v1::StepChunk c;
  for (int i = 0; i < 6; ++i) {
    v1::ContinuousStep* s = c.add_continuous_steps();
    s->set_episode(i < 3 ? 7 : 0);
    s->set_t(i % 3);
    s->add_state(0.1 * i);
    s->add_state(-1e300);
    s->add_action(i == 0 ? 0.0 : 5e-324);
    s->set_done(i == 5);
  }
  // A field this build does not know (number 15, varint 1): kept in the
  // content, as the message copy kept it.
  v1::ContinuousStep with_unknown = c.continuous_steps(4);
  std::string wire = with_unknown.SerializeAsString() + std::string("\x78\x01", 2);
  ASSERT_TRUE(c.mutable_continuous_steps(4)->ParseFromString(wire));
  ExpectSameAsReference(h, {c});
}

TEST(DatasetBuilderBytes, FinishGivesTheParsedContentAndIdOnlyHasNone) {
  v1::StepChunk c;
  v1::FiniteStep* s = c.add_finite_steps();
  s->set_state(1);
  auto content = DatasetBuilder::Create(FiniteHeader());
  ASSERT_TRUE(content.ok());
  ASSERT_TRUE(content->Add(c).ok());
  v1::DatasetInfo info;
  absl::StatusOr<v1::store::DatasetContent> message = content->Finish(&info);
  ASSERT_TRUE(message.ok()) << message.status();
  EXPECT_EQ(SerializeDeterministic(*message), SerializeDeterministic(ReferenceContent(
                                                  FiniteHeader(), {c})));

  auto id_only = DatasetBuilder::Create(FiniteHeader(), DatasetBuilder::Keep::kIdOnly);
  ASSERT_TRUE(id_only.ok());
  ASSERT_TRUE(id_only->Add(c).ok());
  EXPECT_THAT(id_only->Finish(&info).status(),
              StatusIs(absl::StatusCode::kFailedPrecondition));
}

}  // namespace
}  // namespace crirl::convert
