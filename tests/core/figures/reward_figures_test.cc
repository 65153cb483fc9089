// core/figures: the pictures `crirl plot` and the web view share.
#include "core/figures/reward_figures.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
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

// Issue 25: a state whose greedy action's interval overlaps another action's
// is unsettled and its cell hatched; one whose intervals separate is not.
TEST(RewardFigures, UnsettledGreedyActionsAreHatched) {
  Matrix r = Matrix::Constant(501, 6, -1.0);
  r(0, 4) = 2.0;  // state 0: pickup, interval [1.5, 2.5] clear of the others
  r(1, 0) = 1.0;  // state 1: south, but north's interval reaches it
  r(1, 1) = 0.8;
  const std::vector<PairInterval> pairs = {
      {0, 4, 1.5, 2.5}, {0, 0, -1.2, -0.8}, {1, 0, 0.7, 1.3}, {1, 1, 0.5, 0.9}};
  const std::vector<bool> unstable = UnstableGreedy(r, pairs);
  ASSERT_EQ(unstable.size(), 501u);
  EXPECT_FALSE(unstable[0]);
  EXPECT_TRUE(unstable[1]);
  EXPECT_FALSE(unstable[2]);  // no interval at all
  absl::StatusOr<std::string> plain = TaxiRewardSvg(r, "", "reward table");
  absl::StatusOr<std::string> hatched = TaxiRewardSvg(r, "", "reward table", unstable);
  ASSERT_TRUE(plain.ok() && hatched.ok());
  EXPECT_EQ(Count(*plain, "stroke-opacity=\"0.6\""), 0);
  EXPECT_EQ(Count(*hatched, "stroke-opacity=\"0.6\""), 2);  // the cell and the legend's swatch
  EXPECT_THAT(*hatched, HasSubstr(">greedy action not settled by the bootstrap intervals<"));
  EXPECT_THAT(*plain, Not(HasSubstr("not settled")));
  EXPECT_THAT(*hatched, HasSubstr("not settled by the bootstrap intervals"));
}

// The interval-width surface: support intervals [r - 1, r + 2] give width 3
// everywhere (the extension is a convex combination).
TEST(RewardFigures, IntervalWidthSurfaceDrawsUpperMinusLower) {
  const Vector values = Vector::Random(20);
  absl::StatusOr<KnnRewardModel> model =
      KnnRewardModel::Create(Matrix::Random(20, 1), Matrix::Random(20, 1), values);
  ASSERT_TRUE(model.ok()) << model.status();
  BootstrapIntervals b;
  b.lower = values.array() - 1.0;
  b.upper = values.array() + 2.0;
  SurfaceRequest request;
  request.resolution = 8;
  request.interval_width = &b;
  absl::StatusOr<std::string> svg = RewardSurfaceSvg(*model, request);
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_THAT(*svg, HasSubstr("bootstrap interval width"));
  EXPECT_THAT(*svg, HasSubstr("upper - lower"));
  BootstrapIntervals wrong;
  wrong.lower = wrong.upper = Vector::Zero(3);
  request.interval_width = &wrong;
  EXPECT_THAT(RewardSurfaceSvg(*model, request),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bootstrap")));
}

// Taxi-v3's map from core/envs/taxi.h: six walls per panel at the cell
// edges the dynamics block, the four landmark letters in their cells.
TEST(RewardFigures, TaxiMapDrawsTheWallsAndLandmarks) {
  Matrix r = Matrix::Constant(501, 6, -1.0);
  r(0, 4) = 2.0;
  absl::StatusOr<std::string> svg = TaxiRewardSvg(r, "", "reward table");
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_EQ(Count(*svg, "stroke-width=\"3.5\""), 20 * 6 + 1);  // + the legend's wall
  for (const char* letter : {"R", "G", "Y", "B"}) {
    EXPECT_EQ(Count(*svg, absl::StrCat("paint-order=\"stroke\">", letter, "</text>")), 20) << letter;
  }
  // Panel 0 at x0 = 58, y0 = 34 + 20, cells 32 px: the wall between
  // (row 0, col 1) and (row 0, col 2) is x = 58 + 2 * 32 from y 54 to 86;
  // (row 0, col 0)-(row 0, col 1) is open.
  EXPECT_THAT(*svg, HasSubstr("M122.00 54.00L122.00 86.00"));
  EXPECT_THAT(*svg, Not(HasSubstr("M90.00 54.00L90.00 86.00")));
  // R's letter sits in the top-left cell, B's in (row 4, col 3).
  EXPECT_THAT(*svg, HasSubstr("<text x=\"60.24\" y=\"65.52\""));
  EXPECT_THAT(*svg, HasSubstr("<text x=\"156.24\" y=\"193.52\""));
  EXPECT_THAT(*svg, HasSubstr(">wall (R, G, Y, B: the landmarks)<"));
}

// The colour scale spans the visited pairs: an unvisited pair's large
// penalty no longer takes the dark end, and the unvisited states are grey
// and named in the legend.
TEST(RewardFigures, TaxiScaleSpansTheVisitedPairsOnly) {
  Matrix r = Matrix::Constant(501, 6, -50.0);
  r.row(500).setZero();
  const int32_t s0 = 0, s1 = 4;  // (0,0,R,R) and (0,0,G,R)
  r(s0, 0) = 0.0;
  r(s1, 0) = 1.0;
  r(s1, 1) = 0.5;
  const std::vector<bool> visited = VisitedPairFlags(501, 6, {{s0, 0}, {s1, 0}, {s1, 1}, {900, 0}});
  EXPECT_EQ(std::count(visited.begin(), visited.end(), true), 3);
  absl::StatusOr<std::string> svg = TaxiRewardSvg(r, "", "reward table", {}, visited);
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_THAT(*svg, Not(HasSubstr(">-50<")));  // not on the colour bar
  EXPECT_THAT(*svg, HasSubstr(">0.2<"));       // its ticks run 0 .. 1
  EXPECT_EQ(Count(*svg, "fill=\"#fde725\""), 2);  // state s1 (max 1) and the bar's top
  EXPECT_EQ(Count(*svg, "fill=\"#440154\""), 2);  // state s0 (max 0) and the bar's bottom
  EXPECT_EQ(Count(*svg, "fill=\"#f7f7f7\""), 498 + 1);  // the other states + legend
  EXPECT_THAT(*svg, HasSubstr(">state no demonstration visits (not on the colour scale)<"));
  // The same picture from the table alone: the inference finds the pairs.
  absl::StatusOr<std::string> inferred = TaxiRewardSvg(r, "", "reward table");
  ASSERT_TRUE(inferred.ok()) << inferred.status();
  EXPECT_EQ(*inferred, *svg);
  EXPECT_THAT(TaxiRewardSvg(r, "", "--result", {}, {true, false}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("--result: 2 visited flags for 501 x 6 pairs")));
}

// The inference: all-tied rows are unvisited, and the value most of them
// share (the penalty) marks the unvisited pairs of the other rows.
TEST(RewardFigures, InferVisitedPairsFromACompletedTable) {
  Matrix r(6, 3);
  r << -5, -5, -5,  //
      -5, -5, -5,   //
      -5, 2, 3,     // visited actions 1 and 2
      0, 0, 0,      // the absorbing row (another tie value)
      1, 4, 4,      // all visited
      -5, -5, -5;
  const std::vector<bool> v = InferVisitedPairs(r);
  const std::vector<bool> want = {false, false, false, false, false, false, false, true, true,
                                  false, false, false, true,  true,  true,  false, false, false};
  EXPECT_EQ(v, want);
  EXPECT_EQ(InferVisitedPairs(Matrix::Ones(2, 2) + Matrix::Identity(2, 2)),
            std::vector<bool>(4, true));
}

}  // namespace
}  // namespace crirl::figures
