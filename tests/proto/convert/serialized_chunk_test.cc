// DatasetBuilder::TryAddSerializedChunk (the server's path for chunks in
// canonical form) against parsing the same bytes and calling Add: for
// canonical chunks from AppendContinuousStepField, and for chunks a client
// may legally send otherwise (unpacked or reordered fields, explicit
// defaults, longer varints, unknown fields, other episode ids, bad values,
// bad order), the same accepted content, id, counts and errors, and the
// fast path taken for the canonical ones.
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "crirl/v1/crirl.pb.h"
#include "gtest/gtest.h"
#include "proto/convert/dataset_builder.h"

namespace crirl::convert {
namespace {

v1::DatasetHeader Header() {
  v1::DatasetHeader h;
  h.mutable_continuous()->set_state_dim(2);
  h.mutable_continuous()->set_action_dim(1);
  h.set_gamma(0.9);
  return h;
}

struct Result {
  std::string statuses;  // one entry per chunk
  std::string bytes;
  std::string id;
  int64_t steps = 0, episodes = 0;
  int fast = 0;
};

Result Build(const std::vector<std::string>& chunks, bool try_fast) {
  Result r;
  auto b = DatasetBuilder::Create(Header());
  EXPECT_TRUE(b.ok());
  for (const std::string& bytes : chunks) {
    if (try_fast && b->TryAddSerializedChunk(bytes)) {
      ++r.fast;
      r.statuses += "ok;";
      continue;
    }
    v1::StepChunk chunk;
    if (!chunk.ParseFromString(bytes)) {
      r.statuses += "unparseable;";
      continue;
    }
    const absl::Status st = b->Add(chunk);
    r.statuses += st.ok() ? "ok;" : std::string(st.message()) + ";";
  }
  v1::DatasetInfo info;
  auto finished = b->FinishBytes(&info);
  if (finished.ok()) {
    r.bytes = std::string(finished->view());
    r.id = info.dataset_id();
  } else {
    r.statuses += "finish: " + std::string(finished.status().message());
  }
  r.steps = b->num_steps();
  r.episodes = b->num_episodes();
  return r;
}

// One step's chunk field, canonical.
std::string Step(int64_t episode, int32_t t, double s0, double s1, double a,
                 const double* reward, bool done) {
  std::string out;
  const double state[2] = {s0, s1};
  AppendContinuousStepField(v1::StepChunk::kContinuousStepsFieldNumber, episode, t, state, 2, &a,
                            1, reward, done, &out);
  return out;
}

// The same step in a legal but not canonical (or an invalid) encoding.
std::string Variant(std::mt19937& rng, int64_t episode, int32_t t, const double* reward,
                    bool done) {
  v1::StepChunk chunk;
  v1::ContinuousStep* s = chunk.add_continuous_steps();
  s->set_episode(episode);
  s->set_t(t);
  s->add_state(1.0);
  s->add_state(-2.0);
  s->add_action(0.5);
  if (reward != nullptr) s->set_reward(*reward);
  s->set_done(done);
  std::string bytes = chunk.SerializeAsString();
  switch (rng() % 6) {
    case 0:  // an unknown field (15, varint 1) first in the step
      bytes[1] = static_cast<char>(bytes[1] + 2);  // steps are < 126 bytes
      bytes = bytes.substr(0, 2) + std::string("\x78\x01", 2) + bytes.substr(2);
      break;
    case 1: {  // explicit episode 0 / t 0
      std::string payload = bytes.substr(2);
      payload = std::string("\x08\x00\x10\x00", 4) + payload;
      bytes = std::string(1, '\x12') + static_cast<char>(payload.size()) + payload;
      break;
    }
    case 2: {  // state unpacked (two fixed64 fields)
      const std::string state_packed = std::string("\x1a\x10", 2);
      const size_t at = bytes.find(state_packed);
      if (at != std::string::npos) {
        std::string unpacked(1, '\x19');
        unpacked.append(bytes, at + 2, 8);
        unpacked.push_back('\x19');
        unpacked.append(bytes, at + 10, 8);
        bytes = bytes.substr(0, at) + unpacked + bytes.substr(at + 18);  // same length
      }
      break;
    }
    case 3: {  // a longer varint for the step length
      const std::string payload = bytes.substr(2);
      bytes = std::string("\x12", 1) + static_cast<char>(0x80 | payload.size()) + '\x00' + payload;
      break;
    }
    case 4:  // NaN state
      s->set_state(0, std::nan(""));
      bytes = chunk.SerializeAsString();
      break;
    default:  // done = 2 on the wire
      if (done) bytes.back() = '\x02';
      break;
  }
  return bytes;
}

TEST(SerializedChunk, SameContentAndErrorsAsParsingAndTheFastPathIsTaken) {
  std::mt19937 rng(5);
  int fast_total = 0;
  for (int run = 0; run < 1500; ++run) {
    std::vector<std::string> chunks;
    int64_t episode = run % 7 == 0 ? 3 : 0;  // sometimes ids that need renumbering
    int32_t t = 0;
    const bool rewards = run % 2 == 0;
    const int num_chunks = 1 + static_cast<int>(rng() % 4);
    for (int c = 0; c < num_chunks; ++c) {
      std::string chunk;
      const int steps = 1 + static_cast<int>(rng() % 6);
      for (int k = 0; k < steps; ++k) {
        const bool end_episode = rng() % 4 == 0;
        const bool done = end_episode && rng() % 2 == 0;
        double reward = static_cast<double>(rng() % 100) - 50;
        const double* r = rewards ? &reward : nullptr;
        if (rng() % 40 == 0) r = r == nullptr ? &reward : nullptr;  // rewards on some only
        int64_t e = episode;
        int32_t tt = t;
        if (rng() % 50 == 0) tt += 1;              // a gap in t
        if (rng() % 80 == 0) e = 0;                // an old episode again
        if (rng() % 15 == 0) {
          chunk += Variant(rng, e, tt, r, done);
        } else {
          chunk += Step(e, tt, static_cast<double>(rng() % 9), -1.5, 0.25, r, done);
        }
        ++t;
        if (end_episode) {
          ++episode;
          t = 0;
        }
      }
      if (rng() % 60 == 0) chunk = chunk.substr(0, chunk.size() - 1);  // truncated
      chunks.push_back(chunk);
    }
    const Result fast = Build(chunks, true);
    const Result slow = Build(chunks, false);
    ASSERT_EQ(fast.statuses, slow.statuses) << "run " << run;
    ASSERT_EQ(fast.bytes, slow.bytes) << "run " << run;
    ASSERT_EQ(fast.id, slow.id);
    ASSERT_EQ(fast.steps, slow.steps);
    ASSERT_EQ(fast.episodes, slow.episodes);
    fast_total += fast.fast;
  }
  EXPECT_GT(fast_total, 1000) << "canonical chunks should take the fast path";
}

TEST(SerializedChunk, ClientChunksAreTakenAndOthersRefusedUntouched) {
  auto b = DatasetBuilder::Create(Header());
  ASSERT_TRUE(b.ok());
  const double reward = 1;
  EXPECT_TRUE(b->TryAddSerializedChunk(Step(0, 0, 1, 2, 3, &reward, false) +
                                       Step(0, 1, 1, 2, 3, &reward, true) +
                                       Step(1, 0, 1, 2, 3, &reward, false)));
  EXPECT_EQ(b->num_steps(), 3);
  EXPECT_EQ(b->num_episodes(), 2);
  const int64_t size = b->size_bytes();
  // Finite steps, a wrong dimension, a step without reward now, episode 0
  // again: refused, nothing changed.
  EXPECT_FALSE(b->TryAddSerializedChunk(std::string("\x0a\x02\x18\x01", 4)));
  std::string one_dim;
  const double s = 1, a = 2;
  AppendContinuousStepField(2, 1, 1, &s, 1, &a, 1, &reward, false, &one_dim);
  EXPECT_FALSE(b->TryAddSerializedChunk(one_dim));
  EXPECT_FALSE(b->TryAddSerializedChunk(Step(1, 1, 1, 2, 3, nullptr, false)));
  EXPECT_FALSE(b->TryAddSerializedChunk(Step(0, 0, 1, 2, 3, &reward, false)));
  EXPECT_EQ(b->num_steps(), 3);
  EXPECT_EQ(b->size_bytes(), size);
  EXPECT_TRUE(b->TryAddSerializedChunk(Step(1, 1, 1, 2, 3, &reward, false)));
}

}  // namespace
}  // namespace crirl::convert
