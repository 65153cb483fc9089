#include "core/formats/npz_dataset.h"

#include <zip.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/formats/episode_arrays.h"
#include "core/formats/npy.h"

namespace crirl::formats {
namespace {

struct ZipCloser {
  void operator()(zip_t* z) const { zip_discard(z); }
};
using ZipPtr = std::unique_ptr<zip_t, ZipCloser>;

struct ZipFileCloser {
  void operator()(zip_file_t* f) const { zip_fclose(f); }
};

// Upper bound on one member's size (a guard against a damaged header that
// claims terabytes).
constexpr zip_uint64_t kMaxMemberBytes = zip_uint64_t{16} << 30;

absl::StatusOr<std::optional<std::string>> ReadMember(zip_t* zip, const std::string& name,
                                                      const std::string& path) {
  const zip_int64_t index = zip_name_locate(zip, name.c_str(), 0);
  if (index < 0) return std::optional<std::string>();
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_stat_index(zip, index, 0, &st) != 0 || !(st.valid & ZIP_STAT_SIZE) || st.size > kMaxMemberBytes) {
    return absl::InvalidArgumentError(absl::StrCat(path, ":", name, ": unreadable zip entry"));
  }
  std::unique_ptr<zip_file_t, ZipFileCloser> f(zip_fopen_index(zip, index, 0));
  if (f == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat(path, ":", name, ": cannot be opened (", zip_strerror(zip), ")"));
  }
  std::string bytes(st.size, '\0');
  zip_int64_t got = 0;
  while (static_cast<zip_uint64_t>(got) < st.size) {
    const zip_int64_t n = zip_fread(f.get(), bytes.data() + got, st.size - got);
    if (n <= 0) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", name, ": truncated or damaged (",
                                                     zip_file_strerror(f.get()), ")"));
    }
    got += n;
  }
  return std::optional<std::string>(std::move(bytes));
}

absl::StatusOr<std::optional<NumericArray>> Member(zip_t* zip, const std::string& key, const std::string& path) {
  const std::string name = key + ".npy";
  absl::StatusOr<std::optional<std::string>> bytes = ReadMember(zip, name, path);
  if (!bytes.ok()) return bytes.status();
  if (!bytes->has_value()) return std::optional<NumericArray>();
  absl::StatusOr<NumericArray> a = ParseNpy(**bytes, absl::StrCat(path, ":", name));
  if (!a.ok()) return a.status();
  return std::optional<NumericArray>(std::move(*a));
}

}  // namespace

absl::StatusOr<TrajectoryData> ReadNpzDataset(const std::string& path, const DatasetReadOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat(path, ": cannot open (no such file)"));
  }
  int error = 0;
  ZipPtr zip(zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &error));
  if (zip == nullptr) {
    zip_error_t ze;
    zip_error_init_with_code(&ze, error);
    const std::string why = zip_error_strerror(&ze);
    zip_error_fini(&ze);
    return absl::InvalidArgumentError(absl::StrCat(path, ": not a readable .npz (zip) archive: ", why));
  }
  std::map<std::string, std::optional<NumericArray>> m;
  for (const char* key : {"obs", "acts", "indices", "terminal", "rews"}) {
    absl::StatusOr<std::optional<NumericArray>> a = Member(zip.get(), key, path);
    if (!a.ok()) return a.status();
    m[key] = std::move(*a);
  }
  for (const char* key : {"obs", "acts", "indices", "terminal"}) {
    if (!m[key].has_value()) {
      std::vector<std::string> names;
      const zip_int64_t n = zip_get_num_entries(zip.get(), 0);
      for (zip_int64_t i = 0; i < n; ++i) names.push_back(zip_get_name(zip.get(), i, 0));
      return absl::InvalidArgumentError(absl::StrCat(
          path, ": missing ", key, ".npy; imitation's layout has obs, acts, infos, terminal, rews, "
          "indices (the archive holds [", absl::StrJoin(names, ", "), "])"));
    }
  }
  const NumericArray& obs = *m["obs"];
  const NumericArray& acts = *m["acts"];
  const NumericArray& indices = *m["indices"];
  const NumericArray& terminal = *m["terminal"];
  const int64_t num_traj = indices.rows() + 1;
  if (terminal.rows() != num_traj) {
    return absl::InvalidArgumentError(absl::StrCat(path, ":terminal.npy: ", terminal.rows(), " entries for ",
                                                   num_traj, " trajectories (indices.npy has ", indices.rows(), ")"));
  }
  if (obs.rows() != acts.rows() + num_traj) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, ":obs.npy: ", obs.rows(), " rows; ", num_traj, " trajectories of ", acts.rows(),
        " actions need ", acts.rows() + num_traj, " (one final observation each)"));
  }
  if (m["rews"].has_value() && m["rews"]->rows() != acts.rows()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ":rews.npy: ", m["rews"]->rows(), " rewards for ",
                                                   acts.rows(), " actions"));
  }
  std::vector<RawEpisode> episodes;
  int64_t begin = 0;
  for (int64_t i = 0; i < num_traj; ++i) {
    int64_t end = acts.rows();
    if (i + 1 < num_traj) {
      const double v = indices.values[i];
      if (!indices.integral || v < begin || v > acts.rows()) {
        return absl::InvalidArgumentError(absl::StrCat(path, ":indices.npy[", i, "]: ", FormatDouble(v),
                                                       " is not a split point in [", begin, ", ", acts.rows(), "]"));
      }
      end = static_cast<int64_t>(v);
    }
    RawEpisode e;
    e.label = absl::StrCat(path, ":trajectory ", i);
    e.observations_label = path + ":obs.npy";
    e.actions_label = path + ":acts.npy";
    e.rewards_label = path + ":rews.npy";
    e.observations_offset = begin + i;
    e.actions_offset = e.rewards_offset = begin;
    e.observations = obs.Rows(begin + i, end + i + 1);
    e.actions = acts.Rows(begin, end);
    if (m["rews"].has_value()) e.rewards = m["rews"]->Rows(begin, end);
    e.terminated = terminal.values[i] != 0;
    episodes.push_back(std::move(e));
    begin = end;
  }
  return BuildDataset(std::move(episodes), SpaceInfo{}, SpaceInfo{}, options, path);
}

absl::Status WriteNpzDataset(const TrajectoryData& data, const std::string& path) {
  const std::vector<RawEpisode> episodes = ToRawEpisodes(data);
  NumericArray obs, acts, indices, terminal, rews, infos;
  obs.integral = acts.integral = episodes.front().observations.integral;
  indices.integral = terminal.integral = infos.integral = true;
  const bool rewards = episodes.front().rewards.has_value();
  int64_t steps = 0;
  for (size_t i = 0; i < episodes.size(); ++i) {
    const RawEpisode& e = episodes[i];
    const int64_t cols = e.observations.cols();
    obs.values.insert(obs.values.end(), e.observations.values.begin(), e.observations.values.end());
    obs.values.insert(obs.values.end(), e.observations.values.end() - cols, e.observations.values.end());
    acts.values.insert(acts.values.end(), e.actions.values.begin(), e.actions.values.end());
    if (rewards) rews.values.insert(rews.values.end(), e.rewards->values.begin(), e.rewards->values.end());
    steps += e.actions.rows();
    if (i + 1 < episodes.size()) indices.values.push_back(static_cast<double>(steps));
    terminal.values.push_back(e.terminated ? 1 : 0);
  }
  const bool finite = IsFinite(data);
  obs.shape = {steps + static_cast<int64_t>(episodes.size())};
  acts.shape = {steps};
  if (!finite) {
    obs.shape.push_back(episodes.front().observations.cols());
    acts.shape.push_back(episodes.front().actions.cols());
  }
  indices.shape = {static_cast<int64_t>(indices.values.size())};
  terminal.shape = {static_cast<int64_t>(episodes.size())};
  rews.shape = {steps};
  infos.shape = {steps};
  infos.values.assign(steps, 0.0);

  std::vector<std::pair<std::string, std::string>> members = {
      {"obs.npy", SerializeNpy(obs)},         {"acts.npy", SerializeNpy(acts)},
      {"infos.npy", SerializeNpy(infos, true)}, {"terminal.npy", SerializeNpy(terminal, true)},
      {"indices.npy", SerializeNpy(indices)}};
  if (rewards) members.push_back({"rews.npy", SerializeNpy(rews)});

  int error = 0;
  zip_t* zip = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error);
  if (zip == nullptr) return absl::NotFoundError(absl::StrCat(path, ": cannot create"));
  for (const auto& [name, bytes] : members) {
    // libzip reads the buffer at zip_close: `members` outlives it.
    zip_source_t* src = zip_source_buffer(zip, bytes.data(), bytes.size(), 0);
    if (src == nullptr || zip_file_add(zip, name.c_str(), src, ZIP_FL_OVERWRITE) < 0) {
      if (src != nullptr) zip_source_free(src);
      const std::string why = zip_strerror(zip);
      zip_discard(zip);
      return absl::InternalError(absl::StrCat(path, ": cannot add ", name, ": ", why));
    }
  }
  if (zip_close(zip) != 0) {
    const std::string why = zip_strerror(zip);
    zip_discard(zip);
    return absl::InternalError(absl::StrCat(path, ": cannot write: ", why));
  }
  return absl::OkStatus();
}

}  // namespace crirl::formats
