// crirl's HDF5 writers (hdf5_dataset.h): its own layout and Minari's (the
// same episode groups, as a Minari dataset directory with its metadata), and
// D4RL's flat arrays, so that a file crirl writes reads back in the tools
// that define those layouts.
#include "core/formats/hdf5_dataset.h"


#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <utility>
#include <vector>


#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "absl/strings/str_join.h"
#include "core/formats/episode_arrays.h"
#include "core/formats/hdf5_handle.h"
#include "core/formats/minari_metadata.h"
namespace crirl::formats {
namespace {

using hdf5::CreateFile;
using hdf5::Handle;

absl::Status WriteStringAttribute(hid_t loc, const char* name, const std::string& value) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), H5T_VARIABLE);
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(loc, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  const char* p = value.c_str();
  if (!attr.ok() || H5Awrite(attr.get(), type.get(), &p) < 0) {
    return absl::InternalError(absl::StrCat("cannot write attribute ", name));
  }
  return absl::OkStatus();
}

absl::Status WriteNumberAttribute(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, const void* value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(loc, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.ok() || H5Awrite(attr.get(), mem_type, value) < 0) {
    return absl::InternalError(absl::StrCat("cannot write attribute ", name));
  }
  return absl::OkStatus();
}

absl::Status WriteArray(hid_t loc, const char* name, hid_t file_type, hid_t mem_type,
                        const std::vector<hsize_t>& dims, const void* data) {
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  Handle dset(H5Dcreate2(loc, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!dset.ok() || H5Dwrite(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    return absl::InternalError(absl::StrCat("cannot write dataset ", name));
  }
  return absl::OkStatus();
}

std::string BoxJson(int64_t dim) {
  std::vector<std::string> low(dim, "-Infinity"), high(dim, "Infinity");
  return absl::StrCat(R"({"type": "Box", "dtype": "float64", "shape": [)", dim, R"(], "low": [)",
                      absl::StrJoin(low, ", "), R"(], "high": [)", absl::StrJoin(high, ", "), "]}");
}


// The spaces crirl declares for `data`: Discrete of the dataset's sizes
// (EffectiveNumStates / Actions), or Box with infinite bounds.
std::pair<std::string, std::string> SpacesOf(const TrajectoryData& data) {
  if (IsFinite(data)) {
    const auto& f = std::get<FiniteDataset>(data);
    return {absl::StrCat(R"({"type": "Discrete", "dtype": "int64", "start": 0, "n": )", f.EffectiveNumStates(), "}"),
            absl::StrCat(R"({"type": "Discrete", "dtype": "int64", "start": 0, "n": )", f.EffectiveNumActions(), "}")};
  }
  const auto& c = std::get<ContinuousDataset>(data);
  return {BoxJson(c.state_dim), BoxJson(c.action_dim)};
}

double GammaOf(const TrajectoryData& data) {
  return IsFinite(data) ? std::get<FiniteDataset>(data).gamma : std::get<ContinuousDataset>(data).gamma;
}

// Minari's episode layout. `pad_rewards`: write zero rewards for data
// without any (Minari's loader reads a rewards array unconditionally).
absl::Status WriteEpisodes(const TrajectoryData& data, const std::string& path, bool pad_rewards) {
  CRIRL_ASSIGN_OR_RETURN(const Handle file, CreateFile(path));
  const hid_t root = file.get();
  const bool finite = IsFinite(data);
  const std::vector<RawEpisode> episodes = ToRawEpisodes(data);
  int64_t total_steps = 0;
  for (const RawEpisode& e : episodes) total_steps += e.actions.rows();
  const int64_t total_episodes = static_cast<int64_t>(episodes.size());
  const double gamma = GammaOf(data);
  const auto [obs_json, act_json] = SpacesOf(data);
  if (auto st = WriteStringAttribute(root, "observation_space", obs_json); !st.ok()) return st;
  if (auto st = WriteStringAttribute(root, "action_space", act_json); !st.ok()) return st;
  for (auto st : {WriteNumberAttribute(root, "gamma", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &gamma),
                  WriteNumberAttribute(root, "total_episodes", H5T_STD_I64LE, H5T_NATIVE_INT64, &total_episodes),
                  WriteNumberAttribute(root, "total_steps", H5T_STD_I64LE, H5T_NATIVE_INT64, &total_steps),
                  WriteStringAttribute(root, "writer", "crirl convert")}) {
    if (!st.ok()) return st;
  }
  // numpy's bool as h5py stores it: an int8 enum FALSE / TRUE.
  Handle bool_type(H5Tenum_create(H5T_NATIVE_INT8), H5Tclose);
  const int8_t kFalse = 0, kTrue = 1;
  H5Tenum_insert(bool_type.get(), "FALSE", &kFalse);
  H5Tenum_insert(bool_type.get(), "TRUE", &kTrue);
  for (int64_t i = 0; i < total_episodes; ++i) {
    const RawEpisode& e = episodes[i];
    const std::string name = absl::StrCat("episode_", i);
    Handle g(H5Gcreate2(root, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    if (!g.ok()) return absl::InternalError(absl::StrCat(path, ": cannot create group ", name));
    const int64_t t = e.actions.rows();
    for (auto st : {WriteNumberAttribute(g.get(), "id", H5T_STD_I64LE, H5T_NATIVE_INT64, &i),
                    WriteNumberAttribute(g.get(), "total_steps", H5T_STD_I64LE, H5T_NATIVE_INT64, &t)}) {
      if (!st.ok()) return st;
    }
    // T + 1 observations: the last repeats the final state (not in the data).
    std::vector<double> obs = e.observations.values;
    const int64_t obs_cols = e.observations.cols();
    obs.insert(obs.end(), e.observations.values.end() - obs_cols, e.observations.values.end());
    std::vector<hsize_t> obs_dims{static_cast<hsize_t>(t + 1)}, act_dims{static_cast<hsize_t>(t)};
    if (!finite) {
      obs_dims.push_back(static_cast<hsize_t>(obs_cols));
      act_dims.push_back(static_cast<hsize_t>(e.actions.cols()));
    }
    const hid_t value_type = finite ? H5T_STD_I64LE : H5T_IEEE_F64LE;
    std::vector<int8_t> terminations(t, 0), truncations(t, 0);
    terminations[t - 1] = e.terminated ? 1 : 0;
    truncations[t - 1] = e.terminated ? 0 : 1;
    for (auto st : {WriteArray(g.get(), "observations", value_type, H5T_NATIVE_DOUBLE, obs_dims, obs.data()),
                    WriteArray(g.get(), "actions", value_type, H5T_NATIVE_DOUBLE, act_dims, e.actions.values.data()),
                    WriteArray(g.get(), "terminations", bool_type.get(), bool_type.get(), {static_cast<hsize_t>(t)}, terminations.data()),
                    WriteArray(g.get(), "truncations", bool_type.get(), bool_type.get(), {static_cast<hsize_t>(t)}, truncations.data())}) {
      if (!st.ok()) return absl::Status(st.code(), absl::StrCat(path, ":", name, ": ", st.message()));
    }
    if (e.rewards.has_value() || pad_rewards) {
      const std::vector<double> zeros(e.rewards.has_value() ? 0 : t, 0.0);
      const double* rewards = e.rewards.has_value() ? e.rewards->values.data() : zeros.data();
      if (auto st = WriteArray(g.get(), "rewards", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {static_cast<hsize_t>(t)},
                               rewards);
          !st.ok()) {
        return st;
      }
    }
  }
  if (H5Fflush(root, H5F_SCOPE_GLOBAL) < 0) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

}  // namespace

absl::Status WriteHdf5Dataset(const TrajectoryData& data, const std::string& path) {
  return WriteEpisodes(data, path, /*pad_rewards=*/false);
}

absl::Status WriteMinariDirectory(const TrajectoryData& data, const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path data_dir = fs::path(dir) / "data";
  fs::create_directories(data_dir, ec);
  if (ec) return absl::NotFoundError(absl::StrCat(data_dir.string(), ": cannot create (", ec.message(), ")"));
  const std::vector<RawEpisode> episodes = ToRawEpisodes(data);
  MinariMetadata m;
  m.dataset_id = MinariDatasetIdFor(dir);
  m.total_episodes = static_cast<int64_t>(episodes.size());
  int64_t steps = 0;
  bool rewards = true;
  for (const RawEpisode& e : episodes) {
    steps += e.actions.rows();
    rewards = rewards && e.rewards.has_value();
  }
  m.total_steps = steps;
  auto [obs_json, act_json] = SpacesOf(data);
  m.observation_space = std::move(obs_json);
  m.action_space = std::move(act_json);
  m.gamma = GammaOf(data);
  m.rewards_recorded = rewards;
  if (auto st = WriteEpisodes(data, (data_dir / "main_data.hdf5").string(), /*pad_rewards=*/true); !st.ok()) return st;
  const std::string meta_path = (data_dir / "metadata.json").string();
  std::ofstream out(meta_path, std::ios::binary | std::ios::trunc);
  out << MinariMetadataJson(m);
  out.flush();
  if (!out) return absl::InternalError(absl::StrCat(meta_path, ": write failed"));
  return absl::OkStatus();
}

absl::Status WriteD4rlHdf5(const TrajectoryData& data, const std::string& path) {
  CRIRL_ASSIGN_OR_RETURN(const Handle file, CreateFile(path));
  const hid_t root = file.get();
  const bool finite = IsFinite(data);
  const std::vector<RawEpisode> episodes = ToRawEpisodes(data);
  std::vector<double> obs, acts, rews;
  std::vector<int8_t> terminals, timeouts;
  bool rewards = true;
  int64_t obs_cols = 1, act_cols = 1;
  for (const RawEpisode& e : episodes) {
    const int64_t t = e.actions.rows();
    obs_cols = e.observations.cols();
    act_cols = e.actions.cols();
    // crirl's data hold T observations per episode, D4RL's rows too.
    obs.insert(obs.end(), e.observations.values.begin(), e.observations.values.begin() + t * obs_cols);
    acts.insert(acts.end(), e.actions.values.begin(), e.actions.values.end());
    rewards = rewards && e.rewards.has_value();
    if (e.rewards.has_value()) rews.insert(rews.end(), e.rewards->values.begin(), e.rewards->values.end());
    for (int64_t i = 0; i < t; ++i) {
      const bool last = i + 1 == t;
      terminals.push_back(last && e.terminated ? 1 : 0);
      timeouts.push_back(last && !e.terminated ? 1 : 0);
    }
  }
  const hsize_t n = terminals.size();
  std::vector<hsize_t> obs_dims{n}, act_dims{n};
  if (!finite) {
    obs_dims.push_back(static_cast<hsize_t>(obs_cols));
    act_dims.push_back(static_cast<hsize_t>(act_cols));
  }
  const hid_t value_type = finite ? H5T_STD_I64LE : H5T_IEEE_F64LE;
  Handle bool_type(H5Tenum_create(H5T_NATIVE_INT8), H5Tclose);
  const int8_t kFalse = 0, kTrue = 1;
  H5Tenum_insert(bool_type.get(), "FALSE", &kFalse);
  H5Tenum_insert(bool_type.get(), "TRUE", &kTrue);
  const double gamma = GammaOf(data);
  for (auto st : {WriteArray(root, "observations", value_type, H5T_NATIVE_DOUBLE, obs_dims, obs.data()),
                  WriteArray(root, "actions", value_type, H5T_NATIVE_DOUBLE, act_dims, acts.data()),
                  WriteArray(root, "terminals", bool_type.get(), bool_type.get(), {n}, terminals.data()),
                  WriteArray(root, "timeouts", bool_type.get(), bool_type.get(), {n}, timeouts.data()),
                  WriteNumberAttribute(root, "gamma", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &gamma),
                  WriteStringAttribute(root, "writer", "crirl convert")}) {
    if (!st.ok()) return absl::Status(st.code(), absl::StrCat(path, ": ", st.message()));
  }
  if (rewards) {
    if (auto st = WriteArray(root, "rewards", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {n}, rews.data()); !st.ok()) return st;
  }
  if (finite) {
    const auto& f = std::get<FiniteDataset>(data);
    const int64_t ns = f.EffectiveNumStates(), na = f.EffectiveNumActions();
    for (auto st : {WriteNumberAttribute(root, "num_states", H5T_STD_I64LE, H5T_NATIVE_INT64, &ns),
                    WriteNumberAttribute(root, "num_actions", H5T_STD_I64LE, H5T_NATIVE_INT64, &na)}) {
      if (!st.ok()) return st;
    }
  }
  if (H5Fflush(root, H5F_SCOPE_GLOBAL) < 0) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

}  // namespace crirl::formats
