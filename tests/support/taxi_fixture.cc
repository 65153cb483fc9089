#include "tests/support/taxi_fixture.h"

#include <utility>

#include "core/envs/taxi.h"
#include "core/finite/finite_mdp.h"
#include "gtest/gtest.h"
#include "proto/convert/dataset_builder.h"

namespace crirl::testutil {

const taxi::Expert& TaxiExpert() {
  static const taxi::Expert* expert = [] {
    auto e = taxi::MakeExpert();
    EXPECT_TRUE(e.ok()) << e.status();
    return new taxi::Expert(e.ok() ? *std::move(e) : taxi::Expert());
  }();
  return *expert;
}

FiniteDataset SampleTaxi(int32_t num_episodes, uint64_t seed) {
  const taxi::Expert& expert = TaxiExpert();
  SamplingOptions so;
  so.num_episodes = num_episodes;
  so.horizon = taxi::kHorizon;
  so.seed = seed;
  auto dataset = SampleEpisodes(expert.mdp, expert.policy, so);
  EXPECT_TRUE(dataset.ok()) << dataset.status();
  if (!dataset.ok()) return FiniteDataset();
  dataset->num_states = taxi::kNumStates;
  dataset->num_actions = taxi::kNumActions;
  return *std::move(dataset);
}

v1::DatasetHeader TaxiHeader(const std::map<std::string, std::string>& metadata) {
  v1::DatasetHeader header;
  v1::FiniteDomain* f = header.mutable_finite();
  f->set_num_states(taxi::kNumStates);
  f->set_num_actions(taxi::kNumActions);
  f->set_absorbing_state(taxi::kAbsorbingState);
  const Matrix& features = TaxiExpert().features;
  for (Eigen::Index s = 0; s < features.rows(); ++s) {
    v1::FeatureRow* row = f->add_state_features();
    for (Eigen::Index k = 0; k < features.cols(); ++k) row->add_values(features(s, k));
  }
  header.set_gamma(taxi::kGamma);
  header.set_horizon(taxi::kHorizon);
  for (const auto& [key, value] : metadata) (*header.mutable_metadata())[key] = value;
  return header;
}

std::vector<v1::StepChunk> ToChunks(const FiniteDataset& dataset, bool rewards,
                                    Chunking chunking) {
  std::vector<v1::StepChunk> chunks;
  v1::StepChunk chunk;
  for (size_t e = 0; e < dataset.episodes.size(); ++e) {
    const Episode& ep = dataset.episodes[e];
    for (size_t t = 0; t < ep.steps.size(); ++t) {
      v1::FiniteStep* s = chunk.add_finite_steps();
      s->set_episode(static_cast<int64_t>(e));
      s->set_t(static_cast<int32_t>(t));
      s->set_state(ep.steps[t].state);
      s->set_action(ep.steps[t].action);
      if (rewards) s->set_reward(ep.steps[t].reward);
      s->set_done(ep.terminated && t + 1 == ep.steps.size());
      if (chunking == Chunking::kEvery100Steps && chunk.finite_steps_size() == 100) {
        chunks.push_back(std::move(chunk));
        chunk.Clear();
      }
    }
    if (chunking == Chunking::kOnePerEpisode && chunk.finite_steps_size() > 0) {
      chunks.push_back(std::move(chunk));
      chunk.Clear();
    }
  }
  if (chunk.finite_steps_size() > 0) chunks.push_back(std::move(chunk));
  return chunks;
}

BuiltDataset BuildContent(const v1::DatasetHeader& header,
                          const std::vector<v1::StepChunk>& chunks) {
  BuiltDataset out;
  auto builder = convert::DatasetBuilder::Create(header);
  EXPECT_TRUE(builder.ok()) << builder.status();
  if (!builder.ok()) return out;
  for (const v1::StepChunk& c : chunks) {
    const absl::Status st = builder->Add(c);
    EXPECT_TRUE(st.ok()) << st;
  }
  auto content = builder->Finish(&out.info);
  EXPECT_TRUE(content.ok()) << content.status();
  if (content.ok()) out.content = *std::move(content);
  return out;
}

}  // namespace crirl::testutil
