// AppendContinuousStepField and ContentPrefix against protobuf itself: the
// bytes a streaming upload sends and hashes without building messages are
// those the generated serialisers give, so the content id is the same.
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"
#include "gtest/gtest.h"
#include "proto/convert/content_id.h"
#include "proto/convert/dataset_builder.h"

namespace crirl::convert {
namespace {

TEST(StepEncoding, ContinuousStepFieldIsProtobufsSerialisation) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> value(-1e6, 1e6);
  const std::vector<double> specials = {0.0, -0.0, 1e-310, -1e300,
                                        std::numeric_limits<double>::min(), 1.0 / 3.0};
  const std::vector<int64_t> episodes = {0, 1, 127, 128, 16383, 16384, int64_t{1} << 40};
  const std::vector<int32_t> times = {0, 1, 127, 128, 300000, std::numeric_limits<int32_t>::max()};
  for (int i = 0; i < 3000; ++i) {
    const int32_t state_dim = 1 + static_cast<int32_t>(rng() % 20);
    const int32_t action_dim = 1 + static_cast<int32_t>(rng() % 3);
    std::vector<double> state(state_dim), action(action_dim);
    for (double& v : state) v = rng() % 4 == 0 ? specials[rng() % specials.size()] : value(rng);
    for (double& v : action) v = rng() % 4 == 0 ? specials[rng() % specials.size()] : value(rng);
    const double reward = rng() % 3 == 0 ? specials[rng() % specials.size()] : value(rng);
    const bool has_reward = rng() % 2 == 0;
    const bool done = rng() % 2 == 0;
    const int64_t episode = episodes[rng() % episodes.size()];
    const int32_t t = times[rng() % times.size()];

    v1::store::DatasetContent content;
    v1::ContinuousStep* step = content.add_continuous_steps();
    step->set_episode(episode);
    step->set_t(t);
    for (double v : state) step->add_state(v);
    for (double v : action) step->add_action(v);
    if (has_reward) step->set_reward(reward);
    step->set_done(done);
    v1::StepChunk chunk;
    *chunk.add_continuous_steps() = *step;

    for (const auto& [field, expected] :
         {std::pair<int, std::string>{v1::store::DatasetContent::kContinuousStepsFieldNumber,
                                      content.SerializeAsString()},
          std::pair<int, std::string>{v1::StepChunk::kContinuousStepsFieldNumber,
                                      chunk.SerializeAsString()}}) {
      std::string bytes = "prefix";
      AppendContinuousStepField(field, episode, t, state.data(), state_dim, action.data(),
                                action_dim, has_reward ? &reward : nullptr, done, &bytes);
      ASSERT_EQ(bytes, "prefix" + expected) << "case " << i << " field " << field;
    }
  }
}

TEST(StepEncoding, PrefixAndStepsHashToTheBuildersId) {
  v1::DatasetHeader header;
  header.mutable_continuous()->set_state_dim(2);
  header.mutable_continuous()->set_action_dim(1);
  header.set_gamma(0.9);
  header.set_horizon(3);
  (*header.mutable_metadata())["b"] = "2";
  (*header.mutable_metadata())["a"] = "1";
  header.set_expected_num_steps(5);  // integrity fields are not content
  auto builder = DatasetBuilder::Create(header);
  ASSERT_TRUE(builder.ok()) << builder.status();
  std::string bytes = ContentPrefix(header);
  v1::StepChunk chunk;
  const double state[2] = {1.5, -2}, action[1] = {0.25}, reward = 3;
  for (int e = 0; e < 2; ++e) {
    for (int t = 0; t < 3; ++t) {
      v1::ContinuousStep* s = chunk.add_continuous_steps();
      s->set_episode(e);
      s->set_t(t);
      s->add_state(state[0]);
      s->add_state(state[1]);
      s->add_action(action[0]);
      s->set_reward(reward);
      s->set_done(e == 1 && t == 2);
      AppendContinuousStepField(v1::store::DatasetContent::kContinuousStepsFieldNumber, e, t,
                                state, 2, action, 1, &reward, e == 1 && t == 2, &bytes);
    }
  }
  ASSERT_TRUE(builder->Add(chunk).ok());
  v1::DatasetInfo info;
  auto built = builder->FinishBytes(&info);
  ASSERT_TRUE(built.ok()) << built.status();
  EXPECT_EQ(std::string(built->view()), bytes);
  EXPECT_EQ(ContentId(bytes).value(), info.dataset_id());
}

}  // namespace
}  // namespace crirl::convert
