// The CSV readers' results and errors, pinned as the readers gave them
// before the upload work of issue 13 (reused field vectors, one allocation
// per episode): every expected string below was produced by the readers of
// main at 84cd020 on the same inputs and is compared byte for byte (long
// results by length and FNV-1a hash). The inputs cover good and bad files:
// quoted fields, CRLF, BOM, comments and blank lines, missing and extra
// columns, non-numeric and out-of-range values, episode order, lines longer
// than 64 KiB, and a stream that fails part-way.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <streambuf>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/formats/continuous_csv.h"
#include "core/formats/csv.h"
#include "gtest/gtest.h"

namespace crirl::formats::parity {
namespace {

std::string Num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

template <typename T>
std::string Dump(const absl::StatusOr<T>& r, std::string (*ok)(const T&)) {
  if (!r.ok()) {
    return "error " + std::to_string(static_cast<int>(r.status().code())) + " " +
           std::string(r.status().message());
  }
  return ok(*r);
}

std::string Finite(const crirl::FiniteDataset& d) {
  std::string out = "S=" + std::to_string(d.num_states) + " A=" + std::to_string(d.num_actions) +
                    " g=" + Num(d.gamma) + " |";
  for (const crirl::Episode& e : d.episodes) {
    out += e.terminated ? " T:" : " F:";
    for (const crirl::Step& s : e.steps) {
      out += std::to_string(s.state) + "," + std::to_string(s.action) + "," + Num(s.reward) + ";";
    }
  }
  return out;
}

std::string Mat(const crirl::Matrix& m) {
  std::string out = std::to_string(m.rows()) + "x" + std::to_string(m.cols()) + "[";
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) out += Num(m(r, c)) + ",";
    out += ";";
  }
  return out + "]";
}

std::string Continuous(const crirl::ContinuousDataset& d) {
  std::string out = "sd=" + std::to_string(d.state_dim) + " ad=" + std::to_string(d.action_dim) +
                    " g=" + Num(d.gamma) + " |";
  for (const crirl::ContinuousEpisode& e : d.episodes) {
    out += e.terminated ? " T:" : " F:";
    out += Mat(e.states) + Mat(e.actions) + "r" + std::to_string(e.rewards.size()) + "[";
    for (Eigen::Index i = 0; i < e.rewards.size(); ++i) out += Num(e.rewards(i)) + ",";
    out += "]";
  }
  return out;
}

std::string Theta(const crirl::Vector& v) {
  std::string out = std::to_string(v.size()) + "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) out += Num(v(i)) + ",";
  return out + "]";
}

std::string Pairs(const crirl::formats::StateActionPairs& p) {
  std::string out;
  for (size_t i = 0; i < p.states.size(); ++i) {
    out += std::to_string(p.states[i]) + "," + std::to_string(p.actions[i]) + ";";
  }
  return out;
}

std::string Points(const crirl::formats::ContinuousPoints& p) {
  return Mat(p.states) + Mat(p.actions);
}

// kind: finite, continuous, features, theta, pairs, points, detect; a, b:
// num_states / num_actions, expected_num_states, state_dim / action_dim.
std::string RunReader(std::string_view kind, std::string_view input, int a, int b) {
  std::istringstream in{std::string(input)};
  const std::string_view source = "t.csv";
  if (kind == "finite") {
    crirl::formats::TrajectoryCsvOptions o;
    o.num_states = a;
    o.num_actions = b;
    return Dump<crirl::FiniteDataset>(ReadFiniteTrajectories(in, source, o), Finite);
  }
  if (kind == "continuous") {
    return Dump<crirl::ContinuousDataset>(ReadContinuousTrajectories(in, source),
                                          Continuous);
  }
  if (kind == "features") {
    return Dump<crirl::Matrix>(crirl::formats::ReadStateFeatures(in, source, a), Mat);
  }
  if (kind == "theta") return Dump<crirl::Vector>(crirl::formats::ReadTheta(in, source), Theta);
  if (kind == "pairs") {
    return Dump<crirl::formats::StateActionPairs>(crirl::formats::ReadStateActionPairs(in, source), Pairs);
  }
  if (kind == "points") {
    crirl::formats::PointsCsvOptions o;
    o.state_dim = a;
    o.action_dim = b;
    return Dump<crirl::formats::ContinuousPoints>(crirl::formats::ReadPoints(in, source, o), Points);
  }
  return crirl::formats::DetectTrajectoryFormat(in) == crirl::formats::TrajectoryFormat::kContinuous
             ? "continuous"
             : "finite";
}



// Long results are compared by length and FNV-1a hash.
std::string Digest(const std::string& s) {
  if (s.size() <= 240) return s;
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  char b[64];
  std::snprintf(b, sizeof b, "fnv1a:%016llx len:%zu", static_cast<unsigned long long>(h), s.size());
  return b;
}


// A stream buffer that hands out its text a few bytes at a time and fails
// (throws, which the stream turns into badbit) once `fail_at` bytes are out.
class FailingBuf : public std::streambuf {
 public:
  FailingBuf(std::string text, size_t fail_at) : text_(std::move(text)), fail_at_(fail_at) {}

 protected:
  int_type underflow() override {
    if (gptr() < egptr()) return traits_type::to_int_type(*gptr());
    if (next_ >= fail_at_) throw std::runtime_error("disk on fire");
    if (next_ >= text_.size()) return traits_type::eof();
    const size_t n = std::min({size_t{3}, text_.size() - next_, fail_at_ - next_});
    char* p = text_.data() + next_;
    setg(p, p, p + n);
    next_ += n;
    return traits_type::to_int_type(*p);
  }

 private:
  std::string text_;
  size_t next_ = 0, fail_at_;
};

// The finite reader over a stream that fails after `fail_at` bytes.
std::string RunFailing(const std::string& input, size_t fail_at) {
  FailingBuf buf(input, fail_at);
  std::istream in(&buf);
  return Dump<crirl::FiniteDataset>(ReadFiniteTrajectories(in, "t.csv"), Finite);
}

constexpr const char* kH = "episode,t,state,action,reward,done\n";
constexpr const char* kC = "episode,t,state_0,state_1,action_0,reward,done\n";

// A field longer than the readers' 64 KiB block.
std::string LongField() { return std::string(70000, '7'); }

// 4000 CRLF rows (about 70 KB: lines straddle the first block boundary).
std::string ManyRows() {
  std::string rows;
  for (int e = 0; e < 400; ++e) {
    for (int t = 0; t < 10; ++t) {
      rows += std::to_string(e) + "," + std::to_string(t) + "," + std::to_string((e * 7 + t) % 11) +
              "," + std::to_string(t % 3) + "," + (t == 0 ? std::string("-0") : "-" + std::to_string(t / 2) + (t % 2 ? ".5" : "")) +
              "," + (t == 9 ? "1" : "0") + "\r\n";
    }
  }
  return rows;
}

struct Case {
  const char* name;
  const char* kind;  // the reader: see RunReader
  std::string input;
  int a, b;          // sizes / dims passed to the reader
};

std::vector<Case> Cases() {
  return {
      {"FiniteBasic", "finite", std::string(kH) + "0,0,1,2,-1,0\n0,1,3,0,-1,1\n5,0,2,1,0.5,0\n", 0, 0},
      {"FiniteCrlf", "finite", std::string("episode,t,state,action,reward,done\r\n0,0,1,2,-1,0\r\n0,1,3,0,-1,1\r\n"), 0, 0},
      {"FiniteBomCommentsBlankLines", "finite", std::string("\xef\xbb\xbf# comment\n\n  \t\nepisode , t,state ,action\n# mid\n\n0, 0 ,1 ,2  \n  0,1,2,0\t\n"), 0, 0},
      {"FiniteNoTrailingNewline", "finite", std::string("episode,t,state,action\n0,0,1,2\n0,1,2,3"), 0, 0},
      {"FiniteColumnsInAnyOrder", "finite", std::string("done,action,reward,state,t,episode\n0,2,1.5,1,0,9\n1,0,-2e-3,4,1,9\n"), 0, 0},
      {"FiniteSizesFromOptions", "finite", std::string("episode,t,state,action\n0,0,1,2\n"), 10, 5},
      {"FiniteQuotedValue", "finite", std::string("episode,t,state,action\n0,0,\"1\",2\n"), 0, 0},
      {"FiniteQuotedHeader", "finite", std::string("\"episode\",t,state,action\n0,0,1,2\n"), 0, 0},
      {"FiniteMissingRequiredColumn", "finite", std::string("episode,t,state\n0,0,1\n"), 0, 0},
      {"FiniteDuplicateColumn", "finite", std::string("episode,t,state,action,state\n0,0,1,2,1\n"), 0, 0},
      {"FiniteEmptyColumnName", "finite", std::string("episode,t,,action\n0,0,1,2\n"), 0, 0},
      {"FiniteUnknownColumn", "finite", std::string("episode,t,state,action,obs\n0,0,1,2,3\n"), 0, 0},
      {"FiniteNumericHeader", "finite", std::string("0,0,1,2\n0,1,1,2\n"), 0, 0},
      {"FiniteMissingField", "finite", std::string(kH) + "0,0,1,2,-1\n", 0, 0},
      {"FiniteExtraField", "finite", std::string(kH) + "0,0,1,2,-1,0,9\n", 0, 0},
      {"FiniteEmptyLastField", "finite", std::string(kH) + "0,0,1,2,-1,\n", 0, 0},
      {"FiniteNonNumericState", "finite", std::string(kH) + "0,0,x,2,-1,0\n", 0, 0},
      {"FiniteRealState", "finite", std::string(kH) + "0,0,1.5,2,-1,0\n", 0, 0},
      {"FiniteStateOverflow", "finite", std::string(kH) + "0,0,3000000000,2,-1,0\n", 0, 0},
      {"FiniteEpisodeOverflow", "finite", std::string(kH) + "99999999999999999999,0,1,2,-1,0\n", 0, 0},
      {"FiniteSigns", "finite", std::string(kH) + "+4,+0,+1,-0,+1.5,+0\n", 0, 0},
      {"FiniteDoubleSign", "finite", std::string(kH) + "+-4,0,1,0,1,0\n", 0, 0},
      {"FiniteStateOutOfRange", "finite", std::string(kH) + "0,0,10,2,-1,0\n", 10, 6},
      {"FiniteNegativeAction", "finite", std::string(kH) + "0,0,1,-2,-1,0\n", 0, 0},
      {"FiniteActionOutOfRange", "finite", std::string(kH) + "0,0,1,6,-1,0\n", 10, 6},
      {"FiniteRewardNan", "finite", std::string(kH) + "0,0,1,2,nan,0\n", 0, 0},
      {"FiniteRewardInf", "finite", std::string(kH) + "0,0,1,2,-inf,0\n", 0, 0},
      {"FiniteRewardHuge", "finite", std::string(kH) + "0,0,1,2,1e999,0\n", 0, 0},
      {"FiniteRewardTiny", "finite", std::string(kH) + "0,0,1,2,1e-999,0\n", 0, 0},
      {"FiniteRewardWord", "finite", std::string(kH) + "0,0,1,2,abc,0\n", 0, 0},
      {"FiniteRewardHex", "finite", std::string(kH) + "0,0,1,2,0x1p3,0\n", 0, 0},
      {"FiniteDoneTwo", "finite", std::string(kH) + "0,0,1,2,-1,2\n", 0, 0},
      {"FiniteDoneWord", "finite", std::string(kH) + "0,0,1,2,-1,yes\n", 0, 0},
      {"FiniteTimeGap", "finite", std::string(kH) + "0,0,1,2,-1,0\n0,2,1,2,-1,0\n", 0, 0},
      {"FiniteFirstRowNotZero", "finite", std::string(kH) + "0,1,1,2,-1,0\n", 0, 0},
      {"FiniteEpisodeReappears", "finite", std::string(kH) + "0,0,1,2,-1,0\n1,0,1,2,-1,0\n0,0,1,2,-1,0\n", 0, 0},
      {"FiniteDoneNotLast", "finite", std::string(kH) + "0,0,1,2,-1,1\n0,1,1,2,-1,0\n", 0, 0},
      {"FiniteOnlyHeader", "finite", std::string(kH) + "\n# nothing\n", 0, 0},
      {"FiniteEmpty", "finite", std::string(), 0, 0},
      {"FiniteOnlyBlankAndComments", "finite", std::string("\n  \n# x\r\n\r\n"), 0, 0},
      {"FiniteHashAfterData", "finite", std::string(kH) + "0,0,1,2,-1,0 # c\n", 0, 0},
      {"FiniteCarriageReturnInField", "finite", std::string("episode,t,state,action\n0,0,1\r,2\n"), 0, 0},
      {"FiniteNulInField", "finite", std::string("episode,t,state,action\n0,0,1") + std::string(1, '\0') + ",2\n", 0, 0},
      {"FiniteBomNotOnFirstLine", "finite", std::string("\n\xef\xbb\xbf" "episode,t,state,action\n0,0,1,2\n"), 0, 0},
      {"FiniteLongFieldError", "finite", std::string("episode,t,state,action\n0,0,") + LongField() + "x,2\n", 0, 0},
      {"FiniteLongCommentLine", "finite", std::string("#") + LongField() + "\nepisode,t,state,action\n0,0,1,2\n0,1,2,2", 0, 0},
      {"FiniteManyRowsCrlfAcrossBlocks", "finite", std::string(kH) + ManyRows(), 0, 0},
      {"FiniteErrorAfterManyRows", "finite", std::string(kH) + ManyRows() + "400,0,1,2,-1,x\r\n", 0, 0},
      {"FiniteTabsAndSpaces", "finite", std::string("episode\t,\tt , state,action \n \t0\t,0,  1,2\t\n"), 0, 0},
      {"FiniteSemicolonSeparated", "finite", std::string("episode;t;state;action\n0;0;1;2\n"), 0, 0},
      {"ContinuousBasic", "continuous", std::string(kC) + "0,0,0.5,-1,2,1,0\n0,1,0.25,-0.5,1,2,1\n3,0,1e-3,2E2,-4,0,0\n", 0, 0},
      {"ContinuousColumnsInAnyOrder", "continuous", std::string("action_0,state_1,t,episode,state_0\n1.5,2,0,0,3\n2.5,3,1,0,4\n"), 0, 0},
      {"ContinuousCrlfBomComments", "continuous", std::string("\xef\xbb\xbf# c\r\nepisode,t,state_0,state_1,action_0,reward,done\r\n\r\n0,0,1,2,3,4,0\r\n"), 0, 0},
      {"ContinuousIndexGap", "continuous", std::string("episode,t,state_0,state_2,action_0\n0,0,1,2,3\n"), 0, 0},
      {"ContinuousLeadingZero", "continuous", std::string("episode,t,state_01,action_0\n0,0,1,2\n"), 0, 0},
      {"ContinuousDuplicate", "continuous", std::string("episode,t,state_0,state_0,action_0\n0,0,1,2,3\n"), 0, 0},
      {"ContinuousNoActions", "continuous", std::string("episode,t,state_0\n0,0,1\n"), 0, 0},
      {"ContinuousFiniteColumnName", "continuous", std::string("episode,t,state,action_0\n0,0,1,2\n"), 0, 0},
      {"ContinuousNonNumeric", "continuous", std::string(kC) + "0,0,0.5,x,2,1,0\n", 0, 0},
      {"ContinuousQuoted", "continuous", std::string(kC) + "0,0,\"0.5\",1,2,1,0\n", 0, 0},
      {"ContinuousNanAction", "continuous", std::string(kC) + "0,0,0.5,1,nan,1,0\n", 0, 0},
      {"ContinuousMissingField", "continuous", std::string(kC) + "0,0,0.5,1,2,1\n", 0, 0},
      {"ContinuousExtraField", "continuous", std::string(kC) + "0,0,0.5,1,2,1,0,0\n", 0, 0},
      {"ContinuousTimeGap", "continuous", std::string(kC) + "0,0,0.5,1,2,1,0\n0,3,0.5,1,2,1,0\n", 0, 0},
      {"ContinuousReappears", "continuous", std::string(kC) + "0,0,0.5,1,2,1,0\n1,0,0.5,1,2,1,0\n0,0,0.5,1,2,1,0\n", 0, 0},
      {"ContinuousDoneNotLast", "continuous", std::string(kC) + "0,0,0.5,1,2,1,1\n0,1,0.5,1,2,1,0\n", 0, 0},
      {"ContinuousOnlyHeader", "continuous", std::string(kC), 0, 0},
      {"ContinuousEmpty", "continuous", std::string(), 0, 0},
      {"ContinuousMissingEpisode", "continuous", std::string("t,state_0,action_0\n0,1,2\n"), 0, 0},
      {"ContinuousNumericHeader", "continuous", std::string("0,0,1,2\n"), 0, 0},
      {"FeaturesBasic", "features", std::string("state,f0,f1\n1,0.5,1\n0,-1,2e3\n"), 0, 0},
      {"FeaturesMissingState", "features", std::string("state,f0\n0,1\n2,1\n"), 0, 0},
      {"FeaturesBadValue", "features", std::string("state,f0\r\n0,1\r\n1,one\r\n"), 2, 0},
      {"FeaturesDuplicateState", "features", std::string("state,f0\n0,1\n0,2\n"), 0, 0},
      {"ThetaBasic", "theta", std::string("\xef\xbb\xbf" "0.5\n-1\n# c\n2e-3\n"), 0, 0},
      {"ThetaRows", "theta", std::string("1,2\n3,4\n5\n"), 0, 0},
      {"ThetaHeader", "theta", std::string("theta\n1\n"), 0, 0},
      {"PairsBasic", "pairs", std::string("action,state\n1,2\n0,3\n"), 0, 0},
      {"PairsNegative", "pairs", std::string("state,action\n1,-2\n"), 0, 0},
      {"PairsUnknownColumn", "pairs", std::string("state,act\n1,2\n"), 0, 0},
      {"PointsBasic", "points", std::string("state_0,action_0,state_1\n1,2,3\n4,5,6\n"), 0, 0},
      {"PointsWrongDims", "points", std::string("state_0,action_0\n1,2\n"), 2, 1},
      {"PointsBadValue", "points", std::string("state_0,action_0\n1,inf\n"), 0, 0},
      {"DetectContinuous", "detect", std::string("\n# c\nepisode,t,state_0,action_0\n"), 0, 0},
      {"DetectFinite", "detect", std::string("episode,t,state,action\n"), 0, 0},
      {"DetectEmpty", "detect", std::string(), 0, 0},
  };
}

struct Expected {
  const char* name;
  const char* result;
};

// From the readers at 84cd020.
const Expected kExpected[] = {
      {"FiniteBasic",
       "S=0 A=0 g=0.98999999999999999 | T:1,2,-1;3,0,-1; F:2,1,0.5;"},
      {"FiniteCrlf",
       "S=0 A=0 g=0.98999999999999999 | T:1,2,-1;3,0,-1;"},
      {"FiniteBomCommentsBlankLines",
       "S=0 A=0 g=0.98999999999999999 | F:1,2,nan;2,0,nan;"},
      {"FiniteNoTrailingNewline",
       "S=0 A=0 g=0.98999999999999999 | F:1,2,nan;2,3,nan;"},
      {"FiniteColumnsInAnyOrder",
       "S=0 A=0 g=0.98999999999999999 | T:1,2,1.5;4,0,-0.002;"},
      {"FiniteSizesFromOptions",
       "S=10 A=5 g=0.98999999999999999 | F:1,2,nan;"},
      {"FiniteQuotedValue",
       "error 3 t.csv:2:3 (state): \"\\\"1\\\"\" is not an integer"},
      {"FiniteQuotedHeader",
       "error 3 t.csv:1:1 (\"episode\"): unknown column \"\\\"episode\\\"\"; the columns are episode, t, state, action and optionally reward, done"},
      {"FiniteMissingRequiredColumn",
       "error 3 t.csv:1:1: the header is missing the required column \"action\" (required: episode, t, state, action)"},
      {"FiniteDuplicateColumn",
       "error 3 t.csv:1:5 (state): duplicate column \"state\" (also column 3)"},
      {"FiniteEmptyColumnName",
       "error 3 t.csv:1:3: empty column name in the header"},
      {"FiniteUnknownColumn",
       "error 3 t.csv:1:5 (obs): unknown column \"obs\"; the columns are episode, t, state, action and optionally reward, done"},
      {"FiniteNumericHeader",
       "error 3 t.csv:1:1 (0): unknown column \"0\"; the columns are episode, t, state, action and optionally reward, done (the first row must be the header)"},
      {"FiniteMissingField",
       "error 3 t.csv:2:6 (done): missing field: the row has 5 fields but the header has 6"},
      {"FiniteExtraField",
       "error 3 t.csv:2:7: extra field: the row has 7 fields but the header has 6"},
      {"FiniteEmptyLastField",
       "error 3 t.csv:2:6 (done): \"\" is not 0 or 1"},
      {"FiniteNonNumericState",
       "error 3 t.csv:2:3 (state): \"x\" is not an integer"},
      {"FiniteRealState",
       "error 3 t.csv:2:3 (state): \"1.5\" is not an integer"},
      {"FiniteStateOverflow",
       "error 3 t.csv:2:3 (state): \"3000000000\" is out of range for a 32-bit integer"},
      {"FiniteEpisodeOverflow",
       "error 3 t.csv:2:1 (episode): \"99999999999999999999\" is out of range for an integer"},
      {"FiniteSigns",
       "S=0 A=0 g=0.98999999999999999 | F:1,0,1.5;"},
      {"FiniteDoubleSign",
       "error 3 t.csv:2:1 (episode): \"+-4\" is not an integer"},
      {"FiniteStateOutOfRange",
       "error 3 t.csv:2:3 (state): 10 is out of range [0, 10) (num_states = 10)"},
      {"FiniteNegativeAction",
       "error 3 t.csv:2:4 (action): -2 is negative"},
      {"FiniteActionOutOfRange",
       "error 3 t.csv:2:4 (action): 6 is out of range [0, 6) (num_actions = 6)"},
      {"FiniteRewardNan",
       "error 3 t.csv:2:5 (reward): \"nan\" is not a finite number"},
      {"FiniteRewardInf",
       "error 3 t.csv:2:5 (reward): \"-inf\" is not a finite number"},
      {"FiniteRewardHuge",
       "error 3 t.csv:2:5 (reward): \"1e999\" is out of the range of a double"},
      {"FiniteRewardTiny",
       "error 3 t.csv:2:5 (reward): \"1e-999\" is out of the range of a double"},
      {"FiniteRewardWord",
       "error 3 t.csv:2:5 (reward): \"abc\" is not a number"},
      {"FiniteRewardHex",
       "error 3 t.csv:2:5 (reward): \"0x1p3\" is not a number"},
      {"FiniteDoneTwo",
       "error 3 t.csv:2:6 (done): \"2\" is not 0 or 1"},
      {"FiniteDoneWord",
       "error 3 t.csv:2:6 (done): \"yes\" is not 0 or 1"},
      {"FiniteTimeGap",
       "error 3 t.csv:3:2 (t): expected t = 1 in episode 0, got 2"},
      {"FiniteFirstRowNotZero",
       "error 3 t.csv:2:2 (t): expected t = 0 in episode 0 (its first row), got 1"},
      {"FiniteEpisodeReappears",
       "error 3 t.csv:4:1 (episode): episode 0 reappears after episode 1; the rows of an episode must be contiguous (episode 0 ended on line 2)"},
      {"FiniteDoneNotLast",
       "error 3 t.csv:2:6 (done): done = 1 on a row that is not the last of episode 0 (line 3 continues the episode)"},
      {"FiniteOnlyHeader",
       "error 3 t.csv: no data rows (only a header)"},
      {"FiniteEmpty",
       "error 3 t.csv: no data rows (the file is empty)"},
      {"FiniteOnlyBlankAndComments",
       "error 3 t.csv: no data rows (the file is empty)"},
      {"FiniteHashAfterData",
       "error 3 t.csv:2:6 (done): \"0 # c\" is not 0 or 1"},
      {"FiniteCarriageReturnInField",
       "S=0 A=0 g=0.98999999999999999 | F:1,2,nan;"},
      {"FiniteNulInField",
       "error 3 t.csv:2:3 (state): \"1\\x00\" is not an integer"},
      {"FiniteBomNotOnFirstLine",
       "error 3 t.csv:2:1 (\xef\xbb\xbf" "episode): unknown column \"\\xef\\xbb\\xbf\\x65pisode\"; the columns are episode, t, state, action and optionally reward, done"},
      {"FiniteLongFieldError",
       "error 3 t.csv:2:3 (state): \"7777777777777777777777777777777777777777...\" is out of range for an integer"},
      {"FiniteLongCommentLine",
       "S=0 A=0 g=0.98999999999999999 | F:1,2,nan;2,2,nan;"},
      {"FiniteManyRowsCrlfAcrossBlocks",
       "fnv1a:cee927acad3d8cdb len:33594"},
      {"FiniteErrorAfterManyRows",
       "error 3 t.csv:4002:6 (done): \"x\" is not 0 or 1"},
      {"FiniteTabsAndSpaces",
       "S=0 A=0 g=0.98999999999999999 | F:1,2,nan;"},
      {"FiniteSemicolonSeparated",
       "error 3 t.csv:1:1 (episode;t;state;action): unknown column \"episode;t;state;action\"; the columns are episode, t, state, action and optionally reward, done"},
      {"ContinuousBasic",
       "sd=2 ad=1 g=0.98999999999999999 | T:2x2[0.5,-1,;0.25,-0.5,;]2x1[2,;1,;]r2[1,2,] F:1x2[0.001,200,;]1x1[-4,;]r1[0,]"},
      {"ContinuousColumnsInAnyOrder",
       "sd=2 ad=1 g=0.98999999999999999 | F:2x2[3,2,;4,3,;]2x1[1.5,;2.5,;]r0[]"},
      {"ContinuousCrlfBomComments",
       "sd=2 ad=1 g=0.98999999999999999 | F:1x2[1,2,;]1x1[3,;]r1[4,]"},
      {"ContinuousIndexGap",
       "error 3 t.csv:1:4 (state_2): state_2 without state_1: the state columns must be numbered 0, 1, 2, ... without gaps"},
      {"ContinuousLeadingZero",
       "error 3 t.csv:1:3 (state_01): bad column name \"state_01\": the index after \"state_\" must be a decimal integer without leading zeros"},
      {"ContinuousDuplicate",
       "error 3 t.csv:1:4 (state_0): duplicate column \"state_0\" (also column 3)"},
      {"ContinuousNoActions",
       "error 3 t.csv:1:1: the header has no action columns (action_0, action_1, ...)"},
      {"ContinuousFiniteColumnName",
       "fnv1a:a8a911a2f9f248d9 len:254"},
      {"ContinuousNonNumeric",
       "error 3 t.csv:2:4 (state_1): \"x\" is not a number"},
      {"ContinuousQuoted",
       "error 3 t.csv:2:3 (state_0): \"\\\"0.5\\\"\" is not a number"},
      {"ContinuousNanAction",
       "error 3 t.csv:2:5 (action_0): \"nan\" is not a finite number"},
      {"ContinuousMissingField",
       "error 3 t.csv:2:7 (done): missing field: the row has 6 fields but the header has 7"},
      {"ContinuousExtraField",
       "error 3 t.csv:2:8: extra field: the row has 8 fields but the header has 7"},
      {"ContinuousTimeGap",
       "error 3 t.csv:3:2 (t): expected t = 1 in episode 0, got 3"},
      {"ContinuousReappears",
       "error 3 t.csv:4:1 (episode): episode 0 reappears after episode 1; the rows of an episode must be contiguous (episode 0 ended on line 2)"},
      {"ContinuousDoneNotLast",
       "error 3 t.csv:2:7 (done): done = 1 on a row that is not the last of episode 0 (line 3 continues the episode)"},
      {"ContinuousOnlyHeader",
       "error 3 t.csv: no data rows (only a header)"},
      {"ContinuousEmpty",
       "error 3 t.csv: no data rows (the file is empty)"},
      {"ContinuousMissingEpisode",
       "error 3 t.csv:1:1: the header is missing the required column \"episode\" (required: episode, t, state_0.., action_0.. and optionally reward, done)"},
      {"ContinuousNumericHeader",
       "error 3 t.csv:1:1 (0): unknown column \"0\"; the columns are episode, t, state_0.., action_0.. and optionally reward, done (the first row must be the header)"},
      {"FeaturesBasic",
       "2x2[-1,2000,;0.5,1,;]"},
      {"FeaturesMissingState",
       "error 3 t.csv: state 1 has no row; every state 0..2 needs exactly one (inferred from the largest state id, 2)"},
      {"FeaturesBadValue",
       "error 3 t.csv:3:2 (f0): \"one\" is not a number"},
      {"FeaturesDuplicateState",
       "error 3 t.csv:3:1 (state): duplicate state 0 (first on line 2)"},
      {"ThetaBasic",
       "3[0.5,-1,0.002,]"},
      {"ThetaRows",
       "error 3 t.csv:3:2: the row has 1 values but line 1 has 2; all rows must have the same width"},
      {"ThetaHeader",
       "error 3 t.csv:1:1: \"theta\" is not a number (theta files have no header)"},
      {"PairsBasic",
       "2,1;3,0;"},
      {"PairsNegative",
       "error 3 t.csv:2:2 (action): \"-2\" is negative"},
      {"PairsUnknownColumn",
       "error 3 t.csv:1:2: unknown column \"act\" (expected state,action)"},
      {"PointsBasic",
       "2x2[1,3,;4,6,;]2x1[2,;5,;]"},
      {"PointsWrongDims",
       "error 3 t.csv:1:1: the header has 1 state column, expected state_dim = 2"},
      {"PointsBadValue",
       "error 3 t.csv:2:2 (action_0): \"inf\" is not a finite number"},
      {"DetectContinuous",
       "continuous"},
      {"DetectFinite",
       "finite"},
      {"DetectEmpty",
       "finite"},
};

// ReadFiniteTrajectories over a stream that fails after `fail_at` bytes
// (84cd020): the lines before the failure are read, the cut line is not.
const std::pair<size_t, const char*> kExpectedFailing[] = {
      {0, "error 15 t.csv:1: read error"},
      {5, "error 15 t.csv:1: read error"},
      {35, "error 15 t.csv:2: read error"},
      {36, "error 15 t.csv:2: read error"},
      {47, "error 15 t.csv:2: read error"},
      {48, "error 15 t.csv:3: read error"},
      {50, "error 15 t.csv:3: read error"},
      {61, "error 15 t.csv:4: read error"},
      {62, "error 15 t.csv:4: read error"},
      {75, "error 15 t.csv:5: read error"},
      {200, "error 3 t.csv:5:2 (t): \"x\" is not an integer"},
};

TEST(CsvReaderParity, EveryCaseGivesTheResultOrErrorOfBefore) {
  const std::vector<Case> cases = Cases();
  ASSERT_EQ(cases.size(), std::size(kExpected));
  for (size_t i = 0; i < cases.size(); ++i) {
    ASSERT_EQ(std::string(cases[i].name), kExpected[i].name);
    EXPECT_EQ(Digest(RunReader(cases[i].kind, cases[i].input, cases[i].a, cases[i].b)),
              kExpected[i].result)
        << cases[i].name;
  }
}

TEST(CsvReaderParity, AReadErrorIsReportedAfterTheLinesBeforeIt) {
  const std::string input =
      std::string(kH) + "0,0,1,2,-1,0\n0,1,3,0,-1,1\n1,0,2,1,0.5,0\n1,x,2,1,0.5,0\n";
  for (const auto& [fail_at, expected] : kExpectedFailing) {
    EXPECT_EQ(RunFailing(input, fail_at), expected) << "failing after " << fail_at << " bytes";
  }
}

}  // namespace
}  // namespace crirl::formats::parity
