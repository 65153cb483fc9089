// Dietterich's 5x5 Taxi domain (thesis 5.2, Fig. 5.1).
//
//   +---------+
//   |R: | : :G|      R = (0,0), G = (0,4), Y = (4,0), B = (4,3)
//   | : | : : |      '|' are walls between cells
//   | : : : : |
//   | | : | : |
//   |Y| : |B: |
//   +---------+
//
// State id = ((row * 5 + col) * 5 + passenger) * 4 + destination, with
// passenger in {0: R, 1: G, 2: Y, 3: B, 4: in taxi} and destination in
// {0..3}: 500 states; id 500 is the absorbing state entered on a successful
// drop-off. Actions: 0 south, 1 north, 2 east, 3 west, 4 pick-up, 5 drop-off;
// all deterministic. Rewards: -1 per step, +20 for the drop-off at the
// destination with the passenger on board (which ends the episode), -10 for
// an illegal pick-up or drop-off (no state change). Moving into a wall or the
// border leaves the taxi in place (-1). gamma 0.99, horizon 100, uniform
// initial state over the 300 valid starts (passenger waiting at one of the
// four locations, destination a different location).
#ifndef CRIRL_CORE_ENVS_TAXI_H_
#define CRIRL_CORE_ENVS_TAXI_H_

#include <cstdint>
#include <string_view>

#include "absl/status/statusor.h"

#include "core/base/types.h"
#include "core/finite/finite_mdp.h"

namespace crirl::taxi {

inline constexpr int32_t kNumGridStates = 500;
inline constexpr int32_t kAbsorbingState = 500;
inline constexpr int32_t kNumStates = 501;  // including the absorbing state
inline constexpr int32_t kNumActions = 6;
inline constexpr int32_t kPassengerInTaxi = 4;
inline constexpr double kGamma = 0.99;
inline constexpr int32_t kHorizon = 100;
// Policy features per state: the thesis's encoding (Features()) and the
// additive one kept for comparison (AdditiveFeatures()).
inline constexpr int32_t kNumFeatures = 40;
inline constexpr int32_t kNumAdditiveFeatures = 35;

enum Action : int32_t {
  kSouth = 0, kNorth = 1, kEast = 2, kWest = 3, kPickup = 4, kDropoff = 5
};

struct TaxiState {
  int32_t row = 0, col = 0, passenger = 0, destination = 0;
};

int32_t Encode(const TaxiState& state);

// The map drawn above, for pictures (core/figures): kRows x kCols cells.
inline constexpr int32_t kGridRows = 5;
inline constexpr int32_t kGridCols = 5;
inline constexpr int32_t kNumLandmarks = 4;
// True when a wall (or the border, col == kGridCols - 1) stops the taxi
// moving east from (row, col): the dynamics' own test. Precondition: the
// cell is on the grid.
bool WallEast(int32_t row, int32_t col);
// Landmark `location` (0 R, 1 G, 2 Y, 3 B, as `passenger`/`destination`)
// as a state with only row and col set, and its letter.
TaxiState Landmark(int32_t location);
char LandmarkLetter(int32_t location);
// Precondition: 0 <= id < kNumGridStates.
TaxiState Decode(int32_t id);

// The exact model (P, R, mu) with the absorbing state; passes Validate().
FiniteMdp Mdp();

// The policy features zeta_s behind the thesis's Taxi numbers (thesis 5.2:
// "current location, passenger location, destination location, whether the
// passenger has already been picked up"; 40 per state, so 6 x 40 = 240
// Boltzmann parameters, the thesis's count). With the target = the
// destination when the passenger is in the taxi, else the passenger's
// landmark, seven one-hot blocks (a value outside a block's range gives an
// all-zero block):
//   0-24   taxi cell 5 row + col
//   25-28  passenger landmark (in the taxi: all zero)
//   29-32  destination
//   33-34  row direction to the target: 33 target row < row (north),
//          34 target row > row (south); same row: all zero
//   35-36  column direction: 35 target col < col (west), 36 target col > col
//          (east); same column: all zero
//   37-38  37 at the target with the passenger on board (drop-off legal),
//          38 at the target without it (pick-up legal)
//   39     the absorbing state (its only non-zero column)
// The direction and at-target blocks make the optimal policy representable
// by an additive (per-action linear) score; see
// /work/shared/notes/taxi-features.md for the measured consequences.
// kNumStates x kNumFeatures.
Matrix Features();

// The additive encoding without direction-to-target blocks: taxi cell (25) |
// passenger location R,G,Y,B,taxi (5) | destination (4) | on board (1);
// kNumStates x kNumAdditiveFeatures, the absorbing state's row zero. It
// cannot represent the optimal policy (ML fit P(a* | s) about 0.72); kept
// for comparison (`crirl taxi generate --features additive`).
Matrix AdditiveFeatures();

enum class FeatureSet { kThesis, kAdditive };
// "thesis" | "additive".
std::string_view FeatureSetName(FeatureSet set);
// InvalidArgument naming `features` for another name.
absl::StatusOr<FeatureSet> ParseFeatureSet(std::string_view name);
Matrix Features(FeatureSet set);

// A reward table as a Taxi evaluation needs it, kNumStates x kNumActions:
// a kNumStates-row table as it is, or a kNumGridStates-row one (learned on
// gymnasium's Taxi-v3, whose Discrete(500) has no absorbing state) with the
// absorbing state's row appended as zeros, the value the absorbing state's
// reward is translated to (thesis 5.2). InvalidArgument naming `what`
// ("--table: reward table is 499 x 6, Taxi needs 500 or 501 x 6") otherwise.
absl::StatusOr<Matrix> FullRewardTable(Matrix table, std::string_view what);

}  // namespace crirl::taxi

#endif  // CRIRL_CORE_ENVS_TAXI_H_
