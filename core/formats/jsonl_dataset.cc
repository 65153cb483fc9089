#include "core/formats/jsonl_dataset.h"

#include <cstdint>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/formats/episode_arrays.h"

namespace crirl::formats {
namespace {

using nlohmann::json;

constexpr std::string_view kFormat = "crirl.trajectories.v1";

// Renames keys per options.columns: {field, key} reads `key` as `field`;
// field "-" drops the key.
class KeyMap {
 public:
  explicit KeyMap(const DatasetReadOptions& options) {
    for (const auto& [field, key] : options.columns) to_field_[key] = field;
  }
  // Returns the object with crirl's key names, dropping "-" mapped keys.
  json Apply(const json& j) const {
    if (to_field_.empty()) return j;
    json out = json::object();
    for (auto it = j.begin(); it != j.end(); ++it) {
      auto m = to_field_.find(it.key());
      if (m == to_field_.end()) out[it.key()] = it.value();
      else if (m->second != "-") out[m->second] = it.value();
    }
    return out;
  }

 private:
  std::map<std::string, std::string> to_field_;
};

std::string Where(const std::string& path, int64_t line, std::string_view key) {
  return absl::StrCat(path, ":", line, ": ", absl::string_view(key.data(), key.size()));
}

absl::StatusOr<double> Number(const json& v, const std::string& where, bool* integral) {
  if (v.is_number_integer() || v.is_number_unsigned()) {
    if (integral) *integral = true;
    return v.get<double>();
  }
  if (v.is_number_float()) {
    if (integral) *integral = false;
    return v.get<double>();
  }
  return absl::InvalidArgumentError(absl::StrCat(where, ": ", v.dump(), " is not a number"));
}

// Appends one step's value (a number or an array of numbers) to `a`.
absl::Status AppendRow(const json& v, NumericArray& a, const std::string& where, bool first) {
  std::vector<double> row;
  bool integral = true;
  if (v.is_array()) {
    if (v.empty()) return absl::InvalidArgumentError(absl::StrCat(where, ": empty array"));
    for (const json& x : v) {
      bool i = false;
      absl::StatusOr<double> d = Number(x, where, &i);
      if (!d.ok()) return d.status();
      integral = integral && i;
      row.push_back(*d);
    }
  } else {
    bool i = false;
    absl::StatusOr<double> d = Number(v, where, &i);
    if (!d.ok()) return d.status();
    integral = i;
    row.push_back(*d);
  }
  const size_t rank = v.is_array() ? 2 : 1;
  if (first) {
    a.shape = rank == 1 ? std::vector<int64_t>{0} : std::vector<int64_t>{0, static_cast<int64_t>(row.size())};
    a.integral = integral;
  } else if (a.shape.size() != rank || (rank == 2 && a.shape[1] != static_cast<int64_t>(row.size()))) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": ", v.dump(), " has another shape than the previous steps (",
                                                   a.shape.size() == 1 ? "a number" : absl::StrCat(a.shape[1], " values"), ")"));
  }
  a.integral = a.integral && integral;
  a.values.insert(a.values.end(), row.begin(), row.end());
  a.shape[0] += 1;
  return absl::OkStatus();
}

absl::StatusOr<bool> Flag(const json& v, const std::string& where) {
  if (v.is_boolean()) return v.get<bool>();
  if ((v.is_number_integer() || v.is_number_unsigned()) && (v.get<int64_t>() == 0 || v.get<int64_t>() == 1)) {
    return v.get<int64_t>() == 1;
  }
  return absl::InvalidArgumentError(absl::StrCat(where, ": ", v.dump(), " is not a boolean (true/false or 0/1)"));
}

absl::StatusOr<int64_t> Integer(const json& v, const std::string& where) {
  if (v.is_number_integer() || v.is_number_unsigned()) return v.get<int64_t>();
  return absl::InvalidArgumentError(absl::StrCat(where, ": ", v.dump(), " is not an integer"));
}

absl::Status CheckKeys(const json& j, const std::set<std::string>& allowed, const std::string& path, int64_t line) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (allowed.count(it.key()) == 0 && it.key() != "info" && it.key() != "infos") {
      std::string list;
      for (const std::string& k : allowed) list += (list.empty() ? "" : ", ") + k;
      return absl::InvalidArgumentError(absl::StrCat(
          Where(path, line, it.key()), ": unknown key (expected ", list,
          "; rename with --column FIELD=", it.key(), " or drop with --column -=", it.key(), ")"));
    }
  }
  return absl::OkStatus();
}

RawEpisode NewEpisode(const std::string& path, int64_t line) {
  RawEpisode e;
  e.label = absl::StrCat(path, ":", line);
  e.observations_label = absl::StrCat(path, ":", line, ": states");
  e.actions_label = absl::StrCat(path, ":", line, ": actions");
  e.rewards_label = absl::StrCat(path, ":", line, ": rewards");
  return e;
}

}  // namespace

absl::StatusOr<TrajectoryData> ReadJsonlDataset(const std::string& path, const DatasetReadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  const KeyMap keys(options);
  DatasetReadOptions effective = options;
  double file_gamma = 0;
  SpaceInfo obs_space, act_space;
  std::vector<RawEpisode> episodes;
  enum class Mode { kUnknown, kSteps, kEpisodes } mode = Mode::kUnknown;
  std::optional<int64_t> current_episode;
  std::set<int64_t> seen_episodes;
  int64_t expected_t = 0;
  bool last_done = false;
  std::string text;
  int64_t line = 0;
  bool any_content = false;
  while (std::getline(in, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (line == 1 && text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);
    if (text.find_first_not_of(" \t") == std::string::npos) continue;
    json raw = json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (raw.is_discarded() || !raw.is_object()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", line, ": not a JSON object",
                                                     any_content ? "" : " (is this a JSON Lines file? pass --format)"));
    }
    const json j = keys.Apply(raw);
    const bool first = !any_content;
    any_content = true;
    if (first && j.contains("format")) {
      if (!j["format"].is_string() || j["format"].get<std::string>() != kFormat) {
        return absl::InvalidArgumentError(absl::StrCat(Where(path, line, "format"), ": ", j["format"].dump(),
                                                       ", expected \"", std::string(kFormat), "\""));
      }
      if (auto st = CheckKeys(j, {"format", "num_states", "num_actions", "gamma"}, path, line); !st.ok()) return st;
      for (auto [key, space] : {std::pair{"num_states", &obs_space}, std::pair{"num_actions", &act_space}}) {
        if (!j.contains(key)) continue;
        absl::StatusOr<int64_t> n = Integer(j[key], Where(path, line, key));
        if (!n.ok()) return n.status();
        if (*n <= 0 || *n > INT32_MAX) return absl::InvalidArgumentError(absl::StrCat(Where(path, line, key), ": must be positive"));
        space->discrete_n = *n;
      }
      if (j.contains("gamma")) {
        absl::StatusOr<double> g = Number(j["gamma"], Where(path, line, "gamma"), nullptr);
        if (!g.ok()) return g.status();
        file_gamma = *g;
      }
      continue;
    }
    const bool episode_line = j.contains("states") || j.contains("actions");
    const Mode line_mode = episode_line ? Mode::kEpisodes : Mode::kSteps;
    if (mode != Mode::kUnknown && mode != line_mode) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", line, ": an ", episode_line ? "episode" : "step",
                                                     " line in a file of ", episode_line ? "step" : "episode", " lines"));
    }
    mode = line_mode;
    if (episode_line) {
      if (auto st = CheckKeys(j, {"states", "actions", "rewards", "terminated"}, path, line); !st.ok()) return st;
      RawEpisode e = NewEpisode(path, line);
      for (auto [key, array] : {std::pair{"states", &e.observations}, std::pair{"actions", &e.actions}}) {
        if (!j.contains(key) || !j[key].is_array() || j[key].empty()) {
          return absl::InvalidArgumentError(absl::StrCat(Where(path, line, key), ": missing or not a non-empty array"));
        }
        for (size_t i = 0; i < j[key].size(); ++i) {
          if (auto st = AppendRow(j[key][i], *array, absl::StrCat(Where(path, line, key), "[", i, "]"), i == 0); !st.ok()) return st;
        }
      }
      if (j.contains("rewards")) {
        if (!j["rewards"].is_array()) return absl::InvalidArgumentError(absl::StrCat(Where(path, line, "rewards"), ": not an array"));
        NumericArray r;
        for (size_t i = 0; i < j["rewards"].size(); ++i) {
          const std::string where = absl::StrCat(Where(path, line, "rewards"), "[", i, "]");
          if (j["rewards"][i].is_array()) return absl::InvalidArgumentError(absl::StrCat(where, ": not a number"));
          if (auto st = AppendRow(j["rewards"][i], r, where, i == 0); !st.ok()) return st;
        }
        if (r.shape.empty()) r.shape = {0};
        e.rewards = std::move(r);
      }
      if (j.contains("terminated")) {
        absl::StatusOr<bool> t = Flag(j["terminated"], Where(path, line, "terminated"));
        if (!t.ok()) return t.status();
        e.terminated = *t;
      }
      episodes.push_back(std::move(e));
      continue;
    }
    if (auto st = CheckKeys(j, {"episode", "t", "state", "action", "reward", "done"}, path, line); !st.ok()) return st;
    for (const char* key : {"episode", "t", "state", "action"}) {
      if (!j.contains(key)) return absl::InvalidArgumentError(absl::StrCat(Where(path, line, key), ": missing"));
    }
    absl::StatusOr<int64_t> id = Integer(j["episode"], Where(path, line, "episode"));
    if (!id.ok()) return id.status();
    absl::StatusOr<int64_t> t = Integer(j["t"], Where(path, line, "t"));
    if (!t.ok()) return t.status();
    const bool new_episode = !current_episode.has_value() || *current_episode != *id;
    if (new_episode) {
      if (seen_episodes.count(*id) > 0) {
        return absl::InvalidArgumentError(absl::StrCat(Where(path, line, "episode"), ": episode ", *id,
                                                       " reappears after another episode (lines of an episode must be contiguous)"));
      }
      seen_episodes.insert(*id);
      current_episode = *id;
      expected_t = 0;
      episodes.push_back(NewEpisode(path, line));
    } else if (last_done) {
      return absl::InvalidArgumentError(absl::StrCat(Where(path, line - 1, "done"), ": set before the last step of episode ", *id));
    }
    if (*t != expected_t) {
      return absl::InvalidArgumentError(absl::StrCat(Where(path, line, "t"), ": ", *t, ", expected ", expected_t));
    }
    RawEpisode& e = episodes.back();
    // Step lines: errors name the line, not the episode's first line.
    const std::string state_where = Where(path, line, "state"), action_where = Where(path, line, "action");
    if (auto st = AppendRow(j["state"], e.observations, state_where, *t == 0); !st.ok()) return st;
    if (auto st = AppendRow(j["action"], e.actions, action_where, *t == 0); !st.ok()) return st;
    e.observations_label = absl::StrCat(path, ": episode ", *id, ": state at t");
    e.actions_label = absl::StrCat(path, ": episode ", *id, ": action at t");
    e.rewards_label = absl::StrCat(path, ": episode ", *id, ": reward at t");
    if (j.contains("reward") && !j["reward"].is_null()) {
      if (*t == 0) e.rewards = NumericArray{{0}, {}, false};
      if (!e.rewards.has_value()) {
        return absl::InvalidArgumentError(absl::StrCat(Where(path, line, "reward"), ": present here but not on the episode's earlier steps"));
      }
      absl::StatusOr<double> r = Number(j["reward"], Where(path, line, "reward"), nullptr);
      if (!r.ok()) return r.status();
      e.rewards->values.push_back(*r);
      e.rewards->shape[0] += 1;
    } else if (e.rewards.has_value()) {
      return absl::InvalidArgumentError(absl::StrCat(Where(path, line, "reward"), ": missing, the episode's earlier steps have one"));
    }
    last_done = false;
    if (j.contains("done")) {
      absl::StatusOr<bool> d = Flag(j["done"], Where(path, line, "done"));
      if (!d.ok()) return d.status();
      last_done = *d;
      e.terminated = *d;
    }
    ++expected_t;
  }
  if (in.bad()) return absl::InternalError(absl::StrCat(path, ": read error"));
  if (episodes.empty()) return absl::InvalidArgumentError(absl::StrCat(path, ": no steps or episodes"));
  return BuildDataset(std::move(episodes), obs_space, act_space, effective, path, file_gamma);
}

absl::Status WriteJsonlDataset(const TrajectoryData& data, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::NotFoundError(absl::StrCat(path, ": cannot create"));
  json header = {{"format", std::string(kFormat)}};
  if (const auto* f = std::get_if<FiniteDataset>(&data)) {
    if (f->num_states > 0) header["num_states"] = f->num_states;
    if (f->num_actions > 0) header["num_actions"] = f->num_actions;
    header["gamma"] = f->gamma;
  } else {
    header["gamma"] = std::get<ContinuousDataset>(data).gamma;
  }
  out << header.dump() << "\n";
  for (const RawEpisode& e : ToRawEpisodes(data)) {
    auto rows = [](const NumericArray& a) {
      json arr = json::array();
      for (int64_t r = 0; r < a.rows(); ++r) {
        if (a.shape.size() == 1) {
          if (a.integral) arr.push_back(static_cast<int64_t>(a.values[r]));
          else arr.push_back(a.values[r]);
        } else {
          arr.push_back(std::vector<double>(a.values.begin() + r * a.cols(), a.values.begin() + (r + 1) * a.cols()));
        }
      }
      return arr;
    };
    json line = {{"states", rows(e.observations)}, {"actions", rows(e.actions)}};
    if (e.rewards.has_value()) line["rewards"] = rows(*e.rewards);
    line["terminated"] = e.terminated;
    out << line.dump() << "\n";
  }
  out.flush();
  if (!out) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

}  // namespace crirl::formats
