#include "core/formats/minari_metadata.h"

#include <cctype>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>
#include <string>
#include <system_error>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"

namespace crirl::formats {
namespace {

namespace fs = std::filesystem;

bool IsFile(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

absl::StatusOr<std::optional<std::string>> SpaceString(const nlohmann::json& j, const char* key,
                                                       const std::string& path) {
  if (!j.contains(key) || j[key].is_null()) return std::optional<std::string>();
  if (!j[key].is_string()) {
    return absl::InvalidArgumentError(absl::StrCat(path, " (", key, "): expected a serialised space (a JSON string)"));
  }
  return std::optional<std::string>(j[key].get<std::string>());
}

absl::StatusOr<std::optional<int64_t>> Count(const nlohmann::json& j, const char* key, const std::string& path) {
  if (!j.contains(key) || j[key].is_null()) return std::optional<int64_t>();
  if (!j[key].is_number_integer() || j[key].get<int64_t>() < 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, " (", key, "): ", j[key].dump(),
                                                   " is not a non-negative integer"));
  }
  return std::optional<int64_t>(j[key].get<int64_t>());
}

}  // namespace

absl::StatusOr<MinariMetadata> ReadMinariMetadata(const std::string& dir) {
  const fs::path root(dir);
  fs::path data_dir;
  for (const fs::path& candidate : {root, root / "data"}) {
    if (IsFile(candidate / "metadata.json") || IsFile(candidate / "main_data.hdf5")) {
      data_dir = candidate;
      break;
    }
  }
  if (data_dir.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        dir, ": a directory, but not a Minari dataset (no data/metadata.json or data/main_data.hdf5)"));
  }
  MinariMetadata m;
  m.hdf5_path = (data_dir / "main_data.hdf5").string();
  if (!IsFile(data_dir / "metadata.json")) return m;  // Minari 0.4: root attributes
  m.metadata_path = (data_dir / "metadata.json").string();
  std::ifstream in(m.metadata_path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) return absl::NotFoundError(absl::StrCat(m.metadata_path, ": cannot open"));
  // Python's json writes Infinity / NaN (unbounded Box limits, scores).
  const std::string strict =
      absl::StrReplaceAll(text.str(), {{"-Infinity", "null"}, {"Infinity", "null"}, {"NaN", "null"}});
  const nlohmann::json j = nlohmann::json::parse(strict, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(m.metadata_path, ": not a JSON object"));
  }
  if (j.contains("data_format") && !(j["data_format"].is_string() && j["data_format"].get<std::string>() == "hdf5")) {
    return absl::InvalidArgumentError(absl::StrCat(
        m.metadata_path, " (data_format): ", j["data_format"].dump(),
        "; crirl reads Minari's hdf5 storage (re-create the dataset with data_format=\"hdf5\")"));
  }
  auto obs = SpaceString(j, "observation_space", m.metadata_path);
  if (!obs.ok()) return obs.status();
  auto act = SpaceString(j, "action_space", m.metadata_path);
  if (!act.ok()) return act.status();
  auto episodes = Count(j, "total_episodes", m.metadata_path);
  if (!episodes.ok()) return episodes.status();
  auto steps = Count(j, "total_steps", m.metadata_path);
  if (!steps.ok()) return steps.status();
  m.observation_space = *obs;
  m.action_space = *act;
  m.total_episodes = *episodes;
  m.total_steps = *steps;
  if (j.contains("dataset_id") && j["dataset_id"].is_string()) m.dataset_id = j["dataset_id"].get<std::string>();
  if (j.contains("minari_version") && j["minari_version"].is_string()) {
    m.minari_version = j["minari_version"].get<std::string>();
  }
  if (j.contains("gamma") && !j["gamma"].is_null()) {
    if (!j["gamma"].is_number()) {
      return absl::InvalidArgumentError(absl::StrCat(m.metadata_path, " (gamma): ", j["gamma"].dump(), " is not a number"));
    }
    m.gamma = j["gamma"].get<double>();
  }
  if (j.contains("crirl_rewards") && j["crirl_rewards"].is_boolean()) m.rewards_recorded = j["crirl_rewards"].get<bool>();
  return m;
}

std::string MinariMetadataJson(const MinariMetadata& m) {
  nlohmann::ordered_json j;
  j["dataset_id"] = m.dataset_id;
  j["total_episodes"] = m.total_episodes.value_or(0);
  j["total_steps"] = m.total_steps.value_or(0);
  j["data_format"] = "hdf5";
  j["jpeg_encoding"] = false;
  j["observation_space"] = m.observation_space.value_or("");
  j["action_space"] = m.action_space.value_or("");
  j["minari_version"] = m.minari_version.empty() ? kMinariLayoutVersion : m.minari_version;
  if (m.gamma.has_value()) j["gamma"] = *m.gamma;
  if (!m.rewards_recorded) j["crirl_rewards"] = false;
  j["writer"] = "crirl convert";
  return j.dump() + "\n";
}

std::string MinariDatasetIdFor(const std::string& dir) {
  std::string name = fs::path(dir).lexically_normal().filename().string();
  if (name.empty() || name == "." || name == "..") name = fs::absolute(dir).lexically_normal().filename().string();
  for (char& c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) c = '_';
  }
  if (name.empty()) name = "dataset";
  // Minari's DATASET_ID_RE: name "[-_\w]+?" then "-v<digits>" (a version
  // parse_dataset_id needs, int(None) failing otherwise).
  static const std::regex kVersioned(R"(^[-_\w]+-v\d+$)");
  if (!std::regex_match(name, kVersioned)) name += "-v0";
  return name;
}

}  // namespace crirl::formats
