#include "core/envs/taxi.h"

#include <array>
#include <cstddef>

#include "absl/strings/str_cat.h"
#include "core/base/enum_names.h"

namespace crirl::taxi {
namespace {

constexpr int32_t kRows = kGridRows;
constexpr int32_t kCols = kGridCols;
constexpr int32_t kNumLocations = kNumLandmarks;

// The map of taxi.h (and of gym's Taxi-v3), used directly as the wall table:
// cell (row, col) is character kMap[row + 1][2 * col + 1]; the character to
// its right, kMap[row + 1][2 * col + 2], is ':' when the taxi may cross east
// and '|' for a wall or the border (so also the check for moving west from
// col + 1). Reading the walls off the drawing, as gym does, keeps the two in
// sync: walls between (0,1)-(0,2), (1,1)-(1,2), (3,0)-(3,1), (4,0)-(4,1),
// (3,2)-(3,3), (4,2)-(4,3).
constexpr std::array<const char*, kRows + 2> kMap = {
    "+---------+",  //
    "|R: | : :G|",  //
    "| : | : : |",  //
    "| : : : : |",  //
    "| | : | : |",  //
    "|Y| : |B: |",  //
    "+---------+",
};

// The four landmarks R, G, Y, B as (row, col), indexed like `passenger` and
// `destination`.
constexpr std::array<std::array<int32_t, 2>, kNumLocations> kLocations = {{
    {0, 0},  // R
    {0, 4},  // G
    {4, 0},  // Y
    {4, 3},  // B
}};

constexpr double kStepReward = -1.0;
constexpr double kIllegalReward = -10.0;
constexpr double kDeliveryReward = 20.0;

bool CanMoveEast(int32_t row, int32_t col) {
  return kMap[row + 1][2 * col + 2] == ':';
}
bool CanMoveWest(int32_t row, int32_t col) {
  return kMap[row + 1][2 * col] == ':';
}

bool AtLocation(const TaxiState& st, int32_t location) {
  return st.row == kLocations[location][0] && st.col == kLocations[location][1];
}

struct Outcome {
  int32_t next = 0;
  double reward = 0.0;
};

// The deterministic dynamics of one grid state (taxi.h).
Outcome Transition(int32_t id, int32_t action) {
  TaxiState st = Decode(id);
  switch (action) {
    case kSouth:
      if (st.row < kRows - 1) ++st.row;
      return {Encode(st), kStepReward};
    case kNorth:
      if (st.row > 0) --st.row;
      return {Encode(st), kStepReward};
    case kEast:
      if (CanMoveEast(st.row, st.col)) ++st.col;
      return {Encode(st), kStepReward};
    case kWest:
      if (CanMoveWest(st.row, st.col)) --st.col;
      return {Encode(st), kStepReward};
    case kPickup:
      // Legal only at the passenger's waiting location (thesis 5.2: "10 point
      // penalty for illegal pick-up and drop-off").
      if (st.passenger != kPassengerInTaxi && AtLocation(st, st.passenger)) {
        st.passenger = kPassengerInTaxi;
        return {Encode(st), kStepReward};
      }
      return {id, kIllegalReward};
    case kDropoff:
    default:
      // Unlike gym, dropping the passenger at another landmark is illegal
      // too: the only legal drop-off is the delivery, which ends the episode.
      if (st.passenger == kPassengerInTaxi && AtLocation(st, st.destination)) {
        return {kAbsorbingState, kDeliveryReward};
      }
      return {id, kIllegalReward};
  }
}

}  // namespace

bool WallEast(int32_t row, int32_t col) { return !CanMoveEast(row, col); }

TaxiState Landmark(int32_t location) {
  return {kLocations[location][0], kLocations[location][1], 0, 0};
}

char LandmarkLetter(int32_t location) {
  return kMap[kLocations[location][0] + 1][2 * kLocations[location][1] + 1];
}

int32_t Encode(const TaxiState& state) {
  return ((state.row * kCols + state.col) * 5 + state.passenger) *
             kNumLocations +
         state.destination;
}

TaxiState Decode(int32_t id) {
  TaxiState st;
  st.destination = id % kNumLocations;
  id /= kNumLocations;
  st.passenger = id % 5;
  id /= 5;
  st.col = id % kCols;
  st.row = id / kCols;
  return st;
}

FiniteMdp Mdp() {
  FiniteMdp mdp;
  mdp.num_states = kNumStates;
  mdp.num_actions = kNumActions;
  mdp.gamma = kGamma;
  mdp.absorbing_state = kAbsorbingState;
  mdp.transitions.resize(static_cast<size_t>(kNumStates) * kNumActions);
  mdp.reward = Matrix::Zero(kNumStates, kNumActions);
  mdp.initial = Vector::Zero(kNumStates);

  int32_t num_starts = 0;
  for (int32_t id = 0; id < kNumGridStates; ++id) {
    for (int32_t a = 0; a < kNumActions; ++a) {
      const Outcome o = Transition(id, a);
      mdp.transitions[static_cast<size_t>(id) * kNumActions + a] = {
          {o.next, 1.0}};
      mdp.reward(id, a) = o.reward;
    }
    const TaxiState st = Decode(id);
    if (st.passenger != kPassengerInTaxi && st.passenger != st.destination) {
      ++num_starts;
    }
  }
  // Uniform over the 25 * 4 * 3 = 300 valid starts; passenger-at-destination
  // and passenger-on-board states get mu = 0.
  for (int32_t id = 0; id < kNumGridStates; ++id) {
    const TaxiState st = Decode(id);
    if (st.passenger != kPassengerInTaxi && st.passenger != st.destination) {
      mdp.initial(id) = 1.0 / num_starts;
    }
  }
  // The absorbing state self-loops with reward 0 under every action.
  for (int32_t a = 0; a < kNumActions; ++a) {
    mdp.transitions[static_cast<size_t>(kAbsorbingState) * kNumActions + a] = {
        {kAbsorbingState, 1.0}};
  }
  return mdp;
}

Matrix Features() {
  Matrix features = Matrix::Zero(kNumStates, kNumFeatures);
  for (int32_t id = 0; id < kNumGridStates; ++id) {
    const TaxiState st = Decode(id);
    const bool on_board = st.passenger == kPassengerInTaxi;
    const auto& target = kLocations[on_board ? st.destination : st.passenger];
    features(id, st.row * kCols + st.col) = 1.0;                 // 0..24
    if (!on_board) features(id, 25 + st.passenger) = 1.0;        // 25..28
    features(id, 29 + st.destination) = 1.0;                     // 29..32
    if (target[0] != st.row) features(id, target[0] < st.row ? 33 : 34) = 1.0;
    if (target[1] != st.col) features(id, target[1] < st.col ? 35 : 36) = 1.0;
    if (target[0] == st.row && target[1] == st.col) features(id, on_board ? 37 : 38) = 1.0;
  }
  features(kAbsorbingState, 39) = 1.0;
  return features;
}

Matrix AdditiveFeatures() {
  Matrix features = Matrix::Zero(kNumStates, kNumAdditiveFeatures);
  for (int32_t id = 0; id < kNumGridStates; ++id) {
    const TaxiState st = Decode(id);
    features(id, st.row * kCols + st.col) = 1.0;          // 0..24
    features(id, 25 + st.passenger) = 1.0;                // 25..29
    features(id, 30 + st.destination) = 1.0;              // 30..33
    if (st.passenger == kPassengerInTaxi) features(id, 34) = 1.0;  // 34
  }
  return features;
}

constexpr EnumName<FeatureSet> kFeatureSets[] = {{FeatureSet::kThesis, "thesis"},
                                                 {FeatureSet::kAdditive, "additive"}};

std::string_view FeatureSetName(FeatureSet set) { return NameIn(kFeatureSets, set, "thesis"); }

absl::StatusOr<FeatureSet> ParseFeatureSet(std::string_view name) {
  return ParseIn(kFeatureSets, name, "features: unknown encoding ", '"');
}

Matrix Features(FeatureSet set) {
  return set == FeatureSet::kAdditive ? AdditiveFeatures() : Features();
}

absl::StatusOr<Matrix> FullRewardTable(Matrix table, std::string_view what) {
  if ((table.rows() != kNumStates && table.rows() != kNumGridStates) || table.cols() != kNumActions) {
    return absl::InvalidArgumentError(absl::StrCat(std::string(what), ": reward table is ", table.rows(), " x ", table.cols(),
                                                   ", Taxi needs ", kNumGridStates, " or ", kNumStates, " x ",
                                                   kNumActions));
  }
  if (table.rows() == kNumGridStates) {
    table.conservativeResize(kNumStates, Eigen::NoChange);
    table.row(kAbsorbingState).setZero();
  }
  return table;
}

}  // namespace crirl::taxi
