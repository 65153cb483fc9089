// Streaming uploads (Client::UploadContinuousStream, the trailer of the
// wire API) against a real server on 127.0.0.1:0: the same content id as the
// dataset upload, a file error part-way stores nothing, and the trailer's
// integrity checks (DATA_LOSS on a mismatch, nothing after the trailer, a
// field announced twice).
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "client/lib/client.h"
#include "core/formats/continuous_csv.h"
#include "core/formats/dataset_reader.h"
#include "crirl/v1/crirl.pb.h"
#include "proto/convert/content_id.h"
#include "proto/convert/dataset_builder.h"
#include "server/jobs/sqlite_job_store.h"
#include "tests/integration/raw_call.h"
#include "tests/integration/service_harness.h"

namespace crirl {
namespace {

using ::testing::HasSubstr;
using testing_support::HarnessOptions;
using testing_support::kTokenA;
using testing_support::RawStreamCall;
using testing_support::ServiceHarness;

ContinuousDataset RandomDataset(int episodes, bool rewards, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 3.0);
  ContinuousDataset d;
  d.state_dim = 3;
  d.action_dim = 2;
  d.gamma = 0.95;
  for (int e = 0; e < episodes; ++e) {
    ContinuousEpisode& ep = d.episodes.emplace_back();
    const int steps = 1 + static_cast<int>(rng() % 40);
    ep.states = Matrix::NullaryExpr(steps, 3, [&] { return n(rng); });
    ep.actions = Matrix::NullaryExpr(steps, 2, [&] { return n(rng); });
    if (rewards) ep.rewards = Vector::NullaryExpr(steps, [&] { return n(rng); });
    ep.terminated = rng() % 2 == 0;
  }
  return d;
}

int64_t NumDatasets(jobs::SqliteJobStore& store) {
  auto all = store.ListDatasets(jobs::Scope::All(), "", "", 0);
  EXPECT_TRUE(all.ok()) << all.status();
  return all.ok() ? static_cast<int64_t>(all->size()) : -1;
}

class UploadStream : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("crirl_upload_stream_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
    harness_ = ServiceHarness::Start(HarnessOptions{});
    ASSERT_NE(harness_, nullptr);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string WriteCsv(const std::string& name, const std::string& text) const {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }
  static std::string Csv(const ContinuousDataset& d) {
    std::ostringstream out;
    EXPECT_TRUE(formats::WriteContinuousTrajectories(d, out).ok());
    return out.str();
  }

  // Streams the file at `path` (OpenContinuousCsvStream) as the CLI does;
  // `local` gets the file's error.
  absl::StatusOr<client::UploadResult> Stream(const std::string& path,
                                              const client::UploadOptions& options,
                                              absl::Status* local = nullptr) {
    auto file = formats::OpenContinuousCsvStream(path, formats::DatasetFormat::kCsv, {});
    EXPECT_NE(file, nullptr);
    if (file == nullptr) return absl::InternalError("not streamable");
    client::ContinuousStream stream;
    stream.state_dim = file->episodes().state_dim();
    stream.action_dim = file->episodes().action_dim();
    stream.gamma = 0.95;
    stream.longest_episode = file->episodes().LongestEpisode();
    stream.produce = [&](const auto& on_episode) {
      absl::Status st = file->episodes().ReadEpisodes(on_episode);
      if (local != nullptr) *local = st;
      return st;
    };
    return harness_->Connect(kTokenA)->UploadContinuousStream(stream, options);
  }

  grpc::Status RawUpload(const std::vector<std::string>& messages) {
    auto channel = harness_->Channel(false);
    grpc::GenericStub stub(channel);
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    context.AddMetadata("authorization", std::string("Bearer ") + kTokenA);
    return RawStreamCall(stub, &context, "/crirl.v1.CrIrl/UploadDataset", messages);
  }

  std::filesystem::path dir_;
  std::unique_ptr<ServiceHarness> harness_;
};

TEST_F(UploadStream, StreamedFileHasTheIdOfTheDatasetUploadInEveryChunking) {
  for (const bool rewards : {true, false}) {
    const ContinuousDataset d = RandomDataset(60, rewards, rewards ? 1 : 2);
    const std::string path = WriteCsv("d.csv", Csv(d));
    auto reference = harness_->Connect(kTokenA)->UploadContinuous(d, {});
    ASSERT_TRUE(reference.ok()) << reference.status();
    for (const int64_t chunk_bytes : {int64_t{1}, int64_t{700}, int64_t{1} << 18}) {
      for (const bool verify : {true, false}) {
        client::UploadOptions o;
        o.chunk_bytes = chunk_bytes;
        o.verify = verify;
        auto streamed = Stream(path, o);
        ASSERT_TRUE(streamed.ok()) << streamed.status();
        EXPECT_EQ(streamed->dataset.dataset_id(), reference->dataset.dataset_id());
        EXPECT_FALSE(streamed->created);
        EXPECT_EQ(streamed->dataset.num_steps(), reference->dataset.num_steps());
        EXPECT_EQ(streamed->dataset.header().horizon(), reference->dataset.header().horizon());
      }
    }
    // A given horizon and metadata go into the header as with the dataset.
    client::UploadOptions o;
    o.horizon = 7;
    o.metadata = {{"k", "v"}};
    auto with = harness_->Connect(kTokenA)->UploadContinuous(d, o);
    auto streamed = Stream(path, o);
    ASSERT_TRUE(with.ok() && streamed.ok());
    EXPECT_EQ(streamed->dataset.dataset_id(), with->dataset.dataset_id());
  }
}

TEST_F(UploadStream, AFileErrorPartWayCancelsAndStoresNothing) {
  std::string text = Csv(RandomDataset(200, true, 3));
  text += "0,0,1,2,3,4,x,6,0\n";  // episode 0 again, and a bad field
  const std::string path = WriteCsv("bad.csv", text);
  std::istringstream in(text);
  const absl::Status expected = formats::ReadContinuousTrajectories(in, path).status();
  ASSERT_FALSE(expected.ok());
  client::UploadOptions o;
  o.chunk_bytes = 512;  // many chunks are sent before the error
  absl::Status local;
  auto up = Stream(path, o, &local);
  EXPECT_EQ(up.status(), expected);
  EXPECT_EQ(local, expected);
  EXPECT_EQ(NumDatasets(harness_->store()), 0);
}

// A small continuous upload as raw messages: header, one chunk of steps.
struct RawData {
  v1::UploadDatasetRequest header, chunk;
  std::string id;
  int64_t steps = 0;
};
RawData Small() {
  RawData r;
  v1::DatasetHeader* h = r.header.mutable_header();
  h->mutable_continuous()->set_state_dim(1);
  h->mutable_continuous()->set_action_dim(1);
  h->set_gamma(0.9);
  for (int t = 0; t < 5; ++t) {
    v1::ContinuousStep* s = r.chunk.mutable_chunk()->add_continuous_steps();
    s->set_t(t);
    s->add_state(t);
    s->add_action(-t);
  }
  r.steps = 5;
  auto builder = convert::DatasetBuilder::Create(*h);
  EXPECT_TRUE(builder.ok() && builder->Add(r.chunk.chunk()).ok());
  v1::DatasetInfo info;
  EXPECT_TRUE(builder->FinishBytes(&info).ok());
  r.id = info.dataset_id();
  return r;
}

std::string Trailer(const std::string& sha, std::optional<int64_t> steps) {
  v1::UploadDatasetRequest r;
  r.mutable_trailer()->set_expected_sha256(sha);
  if (steps) r.mutable_trailer()->set_expected_num_steps(*steps);
  return r.SerializeAsString();
}

TEST_F(UploadStream, TrailerIntegrityIsCheckedAndMismatchesStoreNothing) {
  const RawData d = Small();
  const std::string header = d.header.SerializeAsString();
  const std::string chunk = d.chunk.SerializeAsString();
  grpc::Status st = RawUpload({header, chunk, Trailer(d.id, d.steps + 1)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DATA_LOSS) << st.error_message();
  EXPECT_THAT(st.error_message(), HasSubstr("trailer.expected_num_steps"));
  st = RawUpload({header, chunk, Trailer(std::string(64, 'a'), d.steps)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DATA_LOSS) << st.error_message();
  EXPECT_THAT(st.error_message(), HasSubstr("trailer.expected_sha256"));
  st = RawUpload({header, chunk, Trailer("sha256:xyz", {})});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  st = RawUpload({header, chunk, Trailer("", 0)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  // Nothing may follow the trailer.
  st = RawUpload({header, Trailer(d.id, d.steps), chunk});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_THAT(st.error_message(), HasSubstr("follows the trailer"));
  // A field announced in the header and again in the trailer.
  v1::UploadDatasetRequest announced = d.header;
  announced.mutable_header()->set_expected_num_steps(d.steps);
  st = RawUpload({announced.SerializeAsString(), chunk, Trailer("", d.steps)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_THAT(st.error_message(), HasSubstr("already announced in the header"));
  EXPECT_EQ(NumDatasets(harness_->store()), 0);

  // Matching: stored, the same id with the 64 hex digits alone, and the
  // header may carry one field and the trailer the other.
  st = RawUpload({header, chunk, Trailer(d.id.substr(7), d.steps)});
  EXPECT_TRUE(st.ok()) << st.error_message();
  st = RawUpload({announced.SerializeAsString(), chunk, Trailer(d.id, {})});
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(NumDatasets(harness_->store()), 1);
}

}  // namespace
}  // namespace crirl
