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

#include "core/finite_mdp.h"
#include "core/types.h"

namespace crirl::taxi {

inline constexpr int32_t kNumGridStates = 500;
inline constexpr int32_t kAbsorbingState = 500;
inline constexpr int32_t kNumStates = 501;  // including the absorbing state
inline constexpr int32_t kNumActions = 6;
inline constexpr int32_t kPassengerInTaxi = 4;
inline constexpr double kGamma = 0.99;
inline constexpr int32_t kHorizon = 100;
// Policy features per state (see Features()).
inline constexpr int32_t kNumFeatures = 35;

enum Action : int32_t {
  kSouth = 0, kNorth = 1, kEast = 2, kWest = 3, kPickup = 4, kDropoff = 5
};

struct TaxiState {
  int32_t row = 0, col = 0, passenger = 0, destination = 0;
};

int32_t Encode(const TaxiState& state);
// Precondition: 0 <= id < kNumGridStates.
TaxiState Decode(int32_t id);

// The exact model (P, R, mu) with the absorbing state; passes Validate().
FiniteMdp Mdp();

// The thesis's policy features zeta_s (thesis 5.2: "current location,
// passenger location, destination location, whether the passenger has already
// been picked up"), one-hot: taxi cell (25) | passenger location R,G,Y,B,taxi
// (5) | destination (4) | on board (1). kNumStates x kNumFeatures; the
// absorbing state's row is zero.
Matrix Features();

}  // namespace crirl::taxi

#endif  // CRIRL_CORE_ENVS_TAXI_H_
