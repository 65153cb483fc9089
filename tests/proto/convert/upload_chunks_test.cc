// proto/convert/upload_chunks: a streaming continuous upload's chunks, built
// as bytes, are exactly the protobuf messages and hash the content's steps.
#include "proto/convert/upload_chunks.h"

#include <string>
#include <vector>

#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"
#include "gtest/gtest.h"
#include "proto/convert/content_id.h"

namespace crirl::convert {
namespace {

TEST(ContinuousChunkEncoder, ChunksParseAsTheStepsAndHashTheContentFields) {
  // Two episodes, state_dim 2, action_dim 1: one with rewards and terminated.
  const std::vector<double> s0 = {0.5, -1, 2, 3}, a0 = {0.25, -0.75}, r0 = {1, -2};
  const std::vector<double> s1 = {4, 5}, a1 = {6};
  ContinuousEpisodeRows e0{2, s0.data(), a0.data(), r0.data(), true};
  ContinuousEpisodeRows e1{1, s1.data(), a1.data(), nullptr, false};

  ContinuousChunkEncoder encoder(2, 1, /*chunk_bytes=*/1);
  EXPECT_TRUE(encoder.empty());
  EXPECT_TRUE(encoder.Take(nullptr).empty());  // nothing pending
  ContentHasher chunked;
  EXPECT_TRUE(encoder.Add(e0, 0));  // full past one byte
  v1::UploadDatasetRequest first;
  ASSERT_TRUE(first.ParseFromString(std::string(encoder.Take(&chunked))));
  EXPECT_TRUE(encoder.empty());
  EXPECT_TRUE(encoder.Add(e1, 1));
  v1::UploadDatasetRequest second;
  ASSERT_TRUE(second.ParseFromString(std::string(encoder.Take(&chunked))));
  EXPECT_EQ(encoder.num_steps(), 3);

  ASSERT_TRUE(first.has_chunk());
  ASSERT_EQ(first.chunk().continuous_steps_size(), 2);
  const v1::ContinuousStep& last = first.chunk().continuous_steps(1);
  EXPECT_EQ(last.episode(), 0);
  EXPECT_EQ(last.t(), 1);
  EXPECT_EQ(last.state(0), 2);
  EXPECT_EQ(last.state(1), 3);
  EXPECT_EQ(last.action(0), -0.75);
  EXPECT_EQ(last.reward(), -2);
  EXPECT_TRUE(last.done());
  ASSERT_EQ(second.chunk().continuous_steps_size(), 1);
  EXPECT_EQ(second.chunk().continuous_steps(0).episode(), 1);
  EXPECT_FALSE(second.chunk().continuous_steps(0).has_reward());
  EXPECT_FALSE(second.chunk().continuous_steps(0).done());

  // The hash covered the steps as the content's step field.
  v1::store::DatasetContent content;
  for (const auto* r : {&first, &second}) {
    for (const v1::ContinuousStep& step : r->chunk().continuous_steps()) {
      *content.add_continuous_steps() = step;
    }
  }
  ContentHasher whole;
  whole.Update(SerializeDeterministic(content));
  EXPECT_EQ(*chunked.Finish(), *whole.Finish());
}

}  // namespace
}  // namespace crirl::convert
