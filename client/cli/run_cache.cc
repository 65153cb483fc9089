#include "client/cli/run_cache.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/formats/json_values.h"

namespace crirl::cli {
namespace {

using nlohmann::json;

absl::StatusOr<Vector> VectorFromJson(const json& j, const std::string& field) {
  if (!j.is_array()) return absl::InvalidArgumentError(absl::StrCat(field, ": not an array"));
  Vector v(static_cast<Eigen::Index>(j.size()));
  for (size_t i = 0; i < j.size(); ++i) {
    if (j[i].is_null()) {
      v(static_cast<Eigen::Index>(i)) = std::numeric_limits<double>::quiet_NaN();
    } else if (j[i].is_number()) {
      v(static_cast<Eigen::Index>(i)) = j[i].get<double>();
    } else {
      return absl::InvalidArgumentError(absl::StrCat(field, "[", i, "]: not a number"));
    }
  }
  return v;
}

// The member `name` of object `j`, or InvalidArgument naming it.
absl::StatusOr<const json*> Member(const json& j, const char* name, const std::string& where) {
  if (!j.is_object() || !j.contains(name)) {
    return absl::InvalidArgumentError(absl::StrCat(where, name, ": missing"));
  }
  return &j.at(name);
}

}  // namespace

json EvaluationResultToJson(const eval::EvaluationResult& r) {
  json metrics = json::array();
  for (const eval::MetricCurves& m : r.metrics) {
    json runs = json::array();
    for (const Vector& v : m.runs) runs.push_back(formats::VectorToJson(v));
    metrics.push_back({{"name", m.name},
                       {"runs", runs},
                       {"num_runs", m.summary.num_runs},
                       {"mean", formats::VectorToJson(m.summary.mean)},
                       {"half_width", formats::VectorToJson(m.summary.half_width)},
                       {"lower", formats::VectorToJson(m.summary.lower)},
                       {"upper", formats::VectorToJson(m.summary.upper)}});
  }
  json reference = json::array();
  for (const auto& [name, value] : r.reference) {
    reference.push_back({{"name", name},
                         {"value", std::isfinite(value) ? json(value) : json(nullptr)}});
  }
  json speed = json::array();
  for (const eval::LearningSpeed& s : r.speed) {
    speed.push_back({{"iteration", s.iteration.has_value() ? json(*s.iteration) : json(nullptr)},
                     {"final_normalised", s.final_normalised},
                     {"best_normalised", s.best_normalised}});
  }
  return {{"iterations", r.iterations}, {"metrics", metrics}, {"seeds", r.seeds},
          {"reference", reference},     {"speed", speed}};
}

absl::StatusOr<eval::EvaluationResult> EvaluationResultFromJson(const json& j) {
  // The document is our own: a structural check per field, then
  // nlohmann's typed get (which throws on a wrong type; caught below).
  try {
    eval::EvaluationResult r;
    absl::StatusOr<const json*> f = Member(j, "iterations", "");
    if (!f.ok()) return f.status();
    r.iterations = (*f)->get<std::vector<int32_t>>();
    if (f = Member(j, "seeds", ""); !f.ok()) return f.status();
    r.seeds = (*f)->get<std::vector<uint64_t>>();
    if (f = Member(j, "metrics", ""); !f.ok()) return f.status();
    for (size_t i = 0; i < (*f)->size(); ++i) {
      const json& m = (**f)[i];
      const std::string where = absl::StrCat("metrics[", i, "].");
      eval::MetricCurves c;
      absl::StatusOr<const json*> g = Member(m, "name", where);
      if (!g.ok()) return g.status();
      c.name = (*g)->get<std::string>();
      if (g = Member(m, "runs", where); !g.ok()) return g.status();
      for (size_t k = 0; k < (*g)->size(); ++k) {
        absl::StatusOr<Vector> v = VectorFromJson((**g)[k], absl::StrCat(where, "runs[", k, "]"));
        if (!v.ok()) return v.status();
        c.runs.push_back(std::move(*v));
      }
      if (g = Member(m, "num_runs", where); !g.ok()) return g.status();
      c.summary.num_runs = (*g)->get<int32_t>();
      for (auto [name, target] : {std::pair{"mean", &c.summary.mean},
                                  std::pair{"half_width", &c.summary.half_width},
                                  std::pair{"lower", &c.summary.lower},
                                  std::pair{"upper", &c.summary.upper}}) {
        if (g = Member(m, name, where); !g.ok()) return g.status();
        absl::StatusOr<Vector> v = VectorFromJson(**g, where + name);
        if (!v.ok()) return v.status();
        *target = std::move(*v);
      }
      r.metrics.push_back(std::move(c));
    }
    if (f = Member(j, "reference", ""); !f.ok()) return f.status();
    for (const json& e : **f) {
      r.reference.emplace_back(e.at("name").get<std::string>(),
                               e.at("value").is_null() ? std::numeric_limits<double>::quiet_NaN()
                                                       : e.at("value").get<double>());
    }
    if (f = Member(j, "speed", ""); !f.ok()) return f.status();
    for (const json& e : **f) {
      eval::LearningSpeed s;
      if (!e.at("iteration").is_null()) s.iteration = e.at("iteration").get<int32_t>();
      s.final_normalised = e.at("final_normalised").get<double>();
      s.best_normalised = e.at("best_normalised").get<double>();
      r.speed.push_back(s);
    }
    return r;
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("run cache entry: ", e.what()));
  }
}

std::string DirectoryRunCache::PathOf(const std::string& key) const {
  uint64_t h = 14695981039346656037ull;  // FNV-1a 64
  for (unsigned char c : key) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return absl::StrFormat("%s/%016x.json", dir_, h);
}

std::optional<eval::EvaluationResult> DirectoryRunCache::Load(const std::string& key) {
  if (!reuse_) return std::nullopt;
  std::ifstream in(PathOf(key), std::ios::binary);
  if (!in) return std::nullopt;
  const json doc = json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("key") ||
      !doc.at("key").is_string() || doc.at("key").get<std::string>() != key ||
      !doc.contains("result")) {
    return std::nullopt;
  }
  absl::StatusOr<eval::EvaluationResult> r = EvaluationResultFromJson(doc.at("result"));
  if (!r.ok()) return std::nullopt;
  ++reused_;
  return std::move(*r);
}

absl::Status DirectoryRunCache::Store(const std::string& key,
                                      const eval::EvaluationResult& result) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) return absl::NotFoundError(absl::StrCat("cannot create ", dir_, ": ", ec.message()));
  // Written to a temporary name and renamed, so an interrupted write never
  // leaves a truncated entry under the real name.
  const std::string path = PathOf(key), tmp = path + ".tmp";
  if (absl::Status st =
          formats::WriteJsonFile(json{{"key", key}, {"result", EvaluationResultToJson(result)}}, tmp);
      !st.ok()) {
    return st;
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot rename ", tmp, ": ", ec.message()));
  ++stored_;
  return absl::OkStatus();
}

}  // namespace crirl::cli
