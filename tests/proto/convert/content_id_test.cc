// proto/convert/content_id: the dataset id is the sha-256 of the deterministic
// content, whatever the chunking or the metadata order.
#include "proto/convert/content_id.h"

#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/proto/convert/convert_fixtures.h"
#include "tests/support/status_matchers.h"

namespace crirl::convert {
namespace {

using ::crirl::testutil::IsOkAndHolds;
using ::testing::MatchesRegex;

// ------------------------------------------------------------ content ids

TEST(ContentId, KnownSha256OfFixedBytes) {
  EXPECT_THAT(ContentId("abc"),
              IsOkAndHolds(
                  "sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"));
  EXPECT_THAT(ContentId(""),
              IsOkAndHolds(
                  "sha256:e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"));
}

TEST(ContentId, SameContentSameIdWhateverTheChunking) {
  const v1::StepChunk all = SmallChunk();
  std::vector<v1::StepChunk> one_by_one;
  for (const v1::FiniteStep& s : all.finite_steps()) {
    v1::StepChunk c;
    *c.add_finite_steps() = s;
    one_by_one.push_back(c);
  }
  const std::string id = IdOf(SmallFiniteHeader(), {all});
  EXPECT_THAT(id, MatchesRegex("sha256:[0-9a-f]{64}"));
  EXPECT_EQ(IdOf(SmallFiniteHeader(), {all}), id);
  EXPECT_EQ(IdOf(SmallFiniteHeader(), one_by_one), id);
}

TEST(ContentId, MetadataInsertionOrderDoesNotMatter) {
  v1::DatasetHeader forward = SmallFiniteHeader();
  v1::DatasetHeader backward = SmallFiniteHeader();
  for (int i = 0; i < 64; ++i) {
    (*forward.mutable_metadata())[absl::StrCat("key", i)] = absl::StrCat("value", i);
  }
  for (int i = 63; i >= 0; --i) {
    (*backward.mutable_metadata())[absl::StrCat("key", i)] = absl::StrCat("value", i);
  }
  EXPECT_EQ(SerializeDeterministic(forward), SerializeDeterministic(backward));
  EXPECT_EQ(IdOf(forward, {SmallChunk()}), IdOf(backward, {SmallChunk()}));
}

TEST(ContentId, DifferentContentDifferentId) {
  const std::string base = IdOf(SmallFiniteHeader(), {SmallChunk()});
  v1::StepChunk other_action = SmallChunk();
  other_action.mutable_finite_steps(4)->set_action(1);
  EXPECT_NE(IdOf(SmallFiniteHeader(), {other_action}), base);
  v1::DatasetHeader other_gamma = SmallFiniteHeader();
  other_gamma.set_gamma(0.91);
  EXPECT_NE(IdOf(other_gamma, {SmallChunk()}), base);
  v1::DatasetHeader labelled = SmallFiniteHeader();
  (*labelled.mutable_metadata())["source"] = "test";
  EXPECT_NE(IdOf(labelled, {SmallChunk()}), base);
}

TEST(ContentId, IdIsTheSha256OfTheDeterministicContent) {
  v1::DatasetInfo info;
  const v1::store::DatasetContent content = Build(SmallFiniteHeader(), {SmallChunk()}, &info);
  EXPECT_THAT(ContentId(SerializeDeterministic(content)), IsOkAndHolds(info.dataset_id()));
}

TEST(ContentHasher, PiecesGiveTheIdOfTheWhole) {
  const std::string whole = "the quick brown fox jumps over the lazy dog";
  for (size_t cut = 0; cut <= whole.size(); cut += 7) {
    ContentHasher hasher;
    hasher.Update(std::string_view(whole).substr(0, cut));
    hasher.Update(std::string_view(whole).substr(cut));
    EXPECT_EQ(hasher.Finish().value(), ContentId(whole).value());
  }
  ContentHasher empty;
  EXPECT_THAT(empty.Finish(), IsOkAndHolds(ContentId("").value()));
  EXPECT_THAT(empty.Finish().status(), testutil::StatusIs(absl::StatusCode::kFailedPrecondition));
}

}  // namespace
}  // namespace crirl::convert
