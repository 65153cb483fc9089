#include "core/experiments/experiments.h"

#include <string>

#include "absl/strings/str_cat.h"

namespace crirl::eval {

const char* MethodName(Method method) {
  switch (method) {
    case Method::kTrueReward: return "true reward";
    case Method::kCrIrl: return "CR-IRL";
    case Method::kAdvantage: return "advantage";
    case Method::kBc: return "BC";
    case Method::kMaxEntIrl: return "ME-IRL";
    case Method::kLpal: return "LPAL";
    case Method::kPvf: return "PVF";
    case Method::kGirlAbsVal: return "GIRL-abs-val";
    case Method::kGirlSquare: return "GIRL-square";
  }
  return "?";
}

absl::StatusOr<Method> ParseMethod(std::string_view name) {
  for (Method m : {Method::kTrueReward, Method::kCrIrl, Method::kAdvantage, Method::kBc,
                   Method::kMaxEntIrl, Method::kLpal, Method::kPvf, Method::kGirlAbsVal,
                   Method::kGirlSquare}) {
    if (name == MethodName(m)) return m;
  }
  return absl::InvalidArgumentError(absl::StrCat("methods: unknown method \"", std::string(name),
                                                 "\""));
}

std::vector<Method> TaxiMethods() {
  return {Method::kTrueReward, Method::kCrIrl, Method::kAdvantage, Method::kBc,
          Method::kMaxEntIrl,  Method::kLpal,  Method::kPvf};
}

std::vector<Method> LqgMethods() {
  return {Method::kTrueReward, Method::kAdvantage, Method::kCrIrl, Method::kGirlAbsVal,
          Method::kGirlSquare};
}

}  // namespace crirl::eval
