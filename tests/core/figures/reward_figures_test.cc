// core/figures: the pictures `crirl plot` and the web view share.
#include "core/figures/reward_figures.h"

#include <cmath>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl::figures {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using testutil::StatusIs;

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(RewardFigures, TaxiShapeIsTheGridWithOrWithoutTheAbsorbingState) {
  EXPECT_TRUE(IsTaxiShaped(500, 6));
  EXPECT_TRUE(IsTaxiShaped(501, 6));
  EXPECT_FALSE(IsTaxiShaped(501, 5));
  EXPECT_FALSE(IsTaxiShaped(502, 6));
  EXPECT_FALSE(IsTaxiShaped(499, 6));
}

TEST(RewardFigures, TaxiMapRefusesOtherShapesNamingTheSource) {
  EXPECT_THAT(TaxiRewardSvg(Matrix::Zero(10, 3), "", "--table"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("--table: reward table is 10 x 3, Taxi needs 501 x 6")));
}

TEST(RewardFigures, TaxiMapHasTwentyPanelsAndTheGreedyGlyphs) {
  Matrix r = Matrix::Constant(501, 6, -1.0);
  r(0, 4) = 2.0;  // state 0 (row 0, col 0, passenger R, destination R): pickup
  absl::StatusOr<std::string> svg = TaxiRewardSvg(r, "", "reward table");
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_EQ(Count(*svg, "passenger "), 20);
  EXPECT_THAT(*svg, HasSubstr("destination B"));
  EXPECT_THAT(*svg, HasSubstr(">P<"));  // the one non-tied state's glyph
  EXPECT_THAT(*svg, Not(HasSubstr(">D<")));
}

TEST(RewardFigures, StateActionMapDrawsEveryCellAndBoundsTheSize) {
  Matrix r(4, 3);
  r << 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11;
  absl::StatusOr<std::string> svg = StateActionRewardSvg(r, "");
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_THAT(*svg, HasSubstr("4 states (rows, 0 at the top) x 3 actions (columns)"));
  EXPECT_GE(Count(*svg, "<rect"), 12);
  EXPECT_THAT(StateActionRewardSvg(r, "", 11),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("4 x 3 cells exceed 11")));
  EXPECT_THAT(StateActionRewardSvg(Matrix(0, 3), ""),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty")));
}

TEST(RewardFigures, DiagnosticsDrawTheRankCutOnlyWhenGiven) {
  const std::vector<double> singular = {1.0, 0.5, 0.1, 1e-9};
  const std::vector<double> eigen = {-2.0, -1.0, -0.5};
  absl::StatusOr<std::string> with = DiagnosticsSvg(singular, 3, eigen);
  ASSERT_TRUE(with.ok()) << with.status();
  EXPECT_THAT(*with, HasSubstr("rank cut (rank 3)"));
  EXPECT_THAT(*with, HasSubstr("stroke-dasharray"));
  EXPECT_EQ(Count(*with, "<g transform=\"translate(0,"), 2);  // two stacked plots
  absl::StatusOr<std::string> without = DiagnosticsSvg(singular, -1, eigen);
  ASSERT_TRUE(without.ok()) << without.status();
  EXPECT_THAT(*without, Not(HasSubstr("rank cut")));
  EXPECT_THAT(DiagnosticsSvg({}, -1, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("no singular values or Hessian eigenvalues")));
}

TEST(RewardFigures, SurfaceNamesTheBadCoordinateByItsFlag) {
  absl::StatusOr<KnnRewardModel> model = KnnRewardModel::Create(
      Matrix::Random(20, 2), Matrix::Random(20, 1), Vector::Random(20));
  ASSERT_TRUE(model.ok()) << model.status();
  SurfaceRequest request;
  request.x = "state_2";
  request.x_flag = "x";
  EXPECT_THAT(RewardSurfaceSvg(*model, request),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("x: \"state_2\" is not state_0..state_1 or action_0..action_0")));
  request.x = "action_0";
  EXPECT_THAT(RewardSurfaceSvg(*model, request),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("name the same coordinate")));
  request.x = "state_1";
  request.resolution = 2;
  EXPECT_THAT(RewardSurfaceSvg(*model, request),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("resolution: 2")));
  request.resolution = 8;
  absl::StatusOr<std::string> svg = RewardSurfaceSvg(*model, request);
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_THAT(*svg, HasSubstr("other coordinates at the support mean"));
  EXPECT_GE(Count(*svg, "<circle"), 20);  // the support overlaid
}

}  // namespace
}  // namespace crirl::figures
