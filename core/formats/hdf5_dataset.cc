// One reader for the two HDF5 layouts the field uses (Minari episode groups,
// D4RL flat arrays), sharing the dataset probing, type checks and error
// messages naming the HDF5 path. The writers are hdf5_writer.cc's.
#include "core/formats/hdf5_dataset.h"

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "core/formats/episode_arrays.h"
#include "core/formats/hdf5_handle.h"
#include "core/formats/hdf5_lzf_filter.h"
#include "core/formats/minari_metadata.h"

namespace crirl::formats {
namespace {

using hdf5::Exists;
using hdf5::Handle;
using hdf5::SilenceHdf5;


std::vector<std::string> MemberNames(hid_t group) {
  std::vector<std::string> names;
  H5G_info_t info;
  if (H5Gget_info(group, &info) < 0) return names;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t n = H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (n < 0) continue;
    std::string name(static_cast<size_t>(n), '\0');
    H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size() + 1,
                       H5P_DEFAULT);
    names.push_back(std::move(name));
  }
  return names;
}

std::string TypeClassName(H5T_class_t c) {
  switch (c) {
    case H5T_STRING: return "string";
    case H5T_COMPOUND: return "compound";
    case H5T_OPAQUE: return "opaque";
    case H5T_BITFIELD: return "bitfield";
    case H5T_REFERENCE: return "reference";
    case H5T_VLEN: return "variable-length";
    case H5T_ARRAY: return "array";
    case H5T_TIME: return "time";
    default: return "unknown";
  }
}

// Why H5Dread failed: a filter of the dataset's pipeline that this libhdf5
// cannot decode (compression from a plugin that is not installed), else a
// damaged file.
std::string ReadFailure(hid_t dset) {
  Handle plist(H5Dget_create_plist(dset), H5Pclose);
  const int filters = plist.ok() ? H5Pget_nfilters(plist.get()) : 0;
  for (int i = 0; i < filters; ++i) {
    unsigned int flags = 0, config = 0;
    size_t cd_nelmts = 0;
    char name[256] = {0};
    const H5Z_filter_t id = H5Pget_filter2(plist.get(), static_cast<unsigned>(i), &flags, &cd_nelmts, nullptr,
                                           sizeof(name), name, &config);
    if (id < 0) continue;
    if (H5Zfilter_avail(id) <= 0) {
      return absl::StrCat("compressed with HDF5 filter ", id, name[0] != '\0' ? absl::StrCat(" (", name, ")") : "",
                          ", which this libhdf5 cannot decode: install the filter's plugin (HDF5_PLUGIN_PATH) "
                          "or rewrite the file with gzip or no compression");
    }
  }
  return "cannot read the data (truncated file?)";
}

// Reads dataset `name` of group `loc` as numbers; `label` = "file:path".
absl::StatusOr<NumericArray> ReadArray(hid_t loc, const std::string& name, const std::string& label) {
  if (!Exists(loc, name)) return absl::InvalidArgumentError(absl::StrCat(label, ": missing"));
  Handle obj(H5Oopen(loc, name.c_str(), H5P_DEFAULT), H5Oclose);
  if (!obj.ok()) return absl::InvalidArgumentError(absl::StrCat(label, ": cannot be opened (damaged file?)"));
  if (H5Iget_type(obj.get()) == H5I_GROUP) {
    return absl::InvalidArgumentError(absl::StrCat(
        label, ": a group with keys [", absl::StrJoin(MemberNames(obj.get()), ", "),
        "] (a nested Dict space); crirl reads flat Box or Discrete arrays: pick one key with "
        "--obs-key NAME or flatten the observations into one array first"));
  }
  if (H5Iget_type(obj.get()) != H5I_DATASET) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": not a dataset"));
  }
  const hid_t dset = obj.get();
  Handle type(H5Dget_type(dset), H5Tclose);
  Handle space(H5Dget_space(dset), H5Sclose);
  if (!type.ok() || !space.ok()) return absl::InvalidArgumentError(absl::StrCat(label, ": unreadable header"));
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 1 || rank > 2) {
    return absl::InvalidArgumentError(absl::StrCat(
        label, ": rank ", rank, " dataset; crirl reads one row per step (rank 1 or 2)"));
  }
  hsize_t dims[2] = {0, 1};
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  NumericArray a;
  a.shape.push_back(static_cast<int64_t>(dims[0]));
  if (rank == 2) a.shape.push_back(static_cast<int64_t>(dims[1]));
  const size_t count = static_cast<size_t>(dims[0]) * (rank == 2 ? dims[1] : 1);
  const H5T_class_t cls = H5Tget_class(type.get());
  if (cls == H5T_INTEGER || cls == H5T_FLOAT) {
    a.integral = cls == H5T_INTEGER;
    a.values.resize(count);
    if (count > 0 && H5Dread(dset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, a.values.data()) < 0) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": ", ReadFailure(dset)));
    }
    return a;
  }
  if (cls == H5T_ENUM) {
    // numpy booleans (h5py writes an int8 enum FALSE = 0, TRUE = 1).
    Handle super(H5Tget_super(type.get()), H5Tclose);
    Handle mem(H5Tget_native_type(type.get(), H5T_DIR_ASCEND), H5Tclose);
    const size_t size = H5Tget_size(mem.get());
    if (!super.ok() || !mem.ok() || size > 8) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": unsupported enum type"));
    }
    const bool is_signed = H5Tget_sign(super.get()) == H5T_SGN_2;
    std::vector<unsigned char> raw(count * size);
    if (count > 0 && H5Dread(dset, mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data()) < 0) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": ", ReadFailure(dset)));
    }
    a.integral = true;
    a.values.resize(count);
    for (size_t i = 0; i < count; ++i) {
      int64_t v = 0;
      if (size == 1) v = is_signed ? static_cast<int8_t>(raw[i]) : raw[i];
      else if (size == 2) { int16_t x; uint16_t u; std::memcpy(&x, &raw[i * 2], 2); std::memcpy(&u, &raw[i * 2], 2); v = is_signed ? x : u; }
      else if (size == 4) { int32_t x; uint32_t u; std::memcpy(&x, &raw[i * 4], 4); std::memcpy(&u, &raw[i * 4], 4); v = is_signed ? x : u; }
      else { std::memcpy(&v, &raw[i * 8], 8); }
      a.values[i] = static_cast<double>(v);
    }
    return a;
  }
  return absl::InvalidArgumentError(absl::StrCat(label, ": ", TypeClassName(cls),
                                                 " data, expected numbers or booleans"));
}

// The observations of `loc`: the array "observations", or with `key`
// (--obs-key) the array "observations/<key>" of a Dict space's group.
absl::StatusOr<NumericArray> ReadObservations(hid_t loc, const std::string& label, const std::string& key) {
  if (key.empty() || !Exists(loc, "observations")) return ReadArray(loc, "observations", label);
  Handle obj(H5Oopen(loc, "observations", H5P_DEFAULT), H5Oclose);
  if (!obj.ok() || H5Iget_type(obj.get()) != H5I_GROUP) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": one array, not a Dict space's group; --obs-key ", key,
                                                   " applies to Dict observations"));
  }
  if (!Exists(obj.get(), key)) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": no key ", key, " (--obs-key); keys: [",
                                                   absl::StrJoin(MemberNames(obj.get()), ", "), "]"));
  }
  return ReadArray(obj.get(), key, absl::StrCat(label, "/", key));
}

// A root attribute as a string (variable or fixed length), if present.
absl::StatusOr<std::optional<std::string>> StringAttribute(hid_t loc, const char* name,
                                                           const std::string& label) {
  if (H5Aexists(loc, name) <= 0) return std::optional<std::string>();
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (!attr.ok() || !type.ok()) return absl::InvalidArgumentError(absl::StrCat(label, ": unreadable"));
  if (H5Tget_class(type.get()) != H5T_STRING) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": expected a string attribute"));
  }
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  if (H5Sget_simple_extent_npoints(space.get()) != 1) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": expected one string"));
  }
  if (H5Tis_variable_str(type.get()) > 0) {
    Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5Tget_cset(type.get()));
    char* buf = nullptr;
    if (H5Aread(attr.get(), mem.get(), &buf) < 0 || buf == nullptr) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": unreadable"));
    }
    std::string s(buf);
    H5free_memory(buf);
    return std::optional<std::string>(std::move(s));
  }
  const size_t size = H5Tget_size(type.get());
  std::string s(size, '\0');
  if (H5Aread(attr.get(), type.get(), s.data()) < 0) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": unreadable"));
  }
  s.resize(std::strlen(s.c_str()));
  return std::optional<std::string>(std::move(s));
}

// A numeric scalar root attribute, if present.
absl::StatusOr<std::optional<double>> NumberAttribute(hid_t loc, const char* name, const std::string& label) {
  if (H5Aexists(loc, name) <= 0) return std::optional<double>();
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  if (!attr.ok() || !type.ok() || !space.ok()) return absl::InvalidArgumentError(absl::StrCat(label, ": unreadable"));
  const H5T_class_t cls = H5Tget_class(type.get());
  if ((cls != H5T_INTEGER && cls != H5T_FLOAT) || H5Sget_simple_extent_npoints(space.get()) != 1) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": expected a number"));
  }
  double v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &v) < 0) return absl::InvalidArgumentError(absl::StrCat(label, ": unreadable"));
  return std::optional<double>(v);
}

// Python's json writes Infinity / NaN for unbounded Box limits and missing
// scores, which strict JSON lacks: they become null (crirl needs neither).
nlohmann::json ParsePythonJson(const std::string& text) {
  const std::string strict = absl::StrReplaceAll(text, {{"-Infinity", "null"}, {"Infinity", "null"}, {"NaN", "null"}});
  return nlohmann::json::parse(strict, nullptr, /*allow_exceptions=*/false);
}

// One space of Minari's serialisation ({"type": "Discrete", "n": 500,
// "start": 0}, {"type": "Box", ...}, {"type": "Dict", "subspaces": {...}}).
// `key` (--obs-key) picks a Dict's subspace.
absl::StatusOr<SpaceInfo> SpaceFromJson(const nlohmann::json& j, const std::string& label, const std::string& key) {
  if (!j.is_object() || !j.contains("type") || !j["type"].is_string()) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": not a serialised space (JSON with a \"type\")"));
  }
  const std::string type = j["type"].get<std::string>();
  if (type == "Dict" && j.contains("subspaces") && j["subspaces"].is_object()) {
    const nlohmann::json& subspaces = j["subspaces"];
    std::vector<std::string> names;
    for (auto it = subspaces.begin(); it != subspaces.end(); ++it) names.push_back(it.key());
    if (key.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": a Dict space with keys [", absl::StrJoin(names, ", "),
                                                     "]; crirl reads Discrete or Box spaces: pick one key with "
                                                     "--obs-key NAME"));
    }
    if (!subspaces.contains(key)) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": --obs-key ", key, " is not a key of the Dict space [",
                                                     absl::StrJoin(names, ", "), "]"));
    }
    return SpaceFromJson(subspaces[key], absl::StrCat(label, "[", key, "]"), "");
  }
  if (!key.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": --obs-key ", key, " applies to a Dict space, this is a ",
                                                   type, " space"));
  }
  SpaceInfo info;
  if (type == "Discrete") {
    if (!j.contains("n") || !j["n"].is_number_integer() || j["n"].get<int64_t>() <= 0 ||
        j["n"].get<int64_t>() > std::numeric_limits<int32_t>::max()) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": Discrete space without a valid \"n\""));
    }
    info.discrete_n = j["n"].get<int64_t>();
    if (j.contains("start") && j["start"].is_number_integer()) info.discrete_start = j["start"].get<int64_t>();
    return info;
  }
  if (type == "Box") {
    info.box = true;
    return info;
  }
  return absl::InvalidArgumentError(absl::StrCat(label, ": a ", type, " space; crirl reads Discrete or Box spaces"));
}

absl::StatusOr<SpaceInfo> ParseSpace(const std::string& text, const std::string& label, const std::string& key) {
  const nlohmann::json j = ParsePythonJson(text);
  if (j.is_discarded()) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": not a serialised space (JSON with a \"type\")"));
  }
  return SpaceFromJson(j, label, key);
}

absl::StatusOr<SpaceInfo> SpaceOf(hid_t root, const std::string& source, const char* space_attr,
                                  const char* size_attr, const std::string& key) {
  const std::string label = absl::StrCat(source, ":@", space_attr);
  absl::StatusOr<std::optional<std::string>> text = StringAttribute(root, space_attr, label);
  if (!text.ok()) return text.status();
  if (text->has_value()) return ParseSpace(**text, label, key);
  const std::string size_label = absl::StrCat(source, ":@", size_attr);
  absl::StatusOr<std::optional<double>> n = NumberAttribute(root, size_attr, size_label);
  if (!n.ok()) return n.status();
  SpaceInfo info;
  if (n->has_value()) {
    if (!(**n >= 1 && **n <= std::numeric_limits<int32_t>::max() && **n == static_cast<int64_t>(**n))) {
      return absl::InvalidArgumentError(absl::StrCat(size_label, ": ", FormatDouble(**n), " is not a positive integer"));
    }
    info.discrete_n = static_cast<int64_t>(**n);
  }
  return info;
}

// terminations / terminals: only the last step of an episode may be set.
absl::StatusOr<bool> LastFlag(const std::optional<NumericArray>& flags, int64_t steps, const std::string& label) {
  if (!flags.has_value()) return false;
  if (flags->rows() != steps || flags->cols() != 1) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": ", flags->rows(), " entries for ", steps, " steps"));
  }
  for (int64_t i = 0; i + 1 < steps; ++i) {
    if (flags->values[i] != 0) {
      return absl::InvalidArgumentError(absl::StrCat(label, "[", i, "]: set before the episode's last step ", steps - 1));
    }
  }
  return flags->values[steps - 1] != 0;
}

absl::StatusOr<std::vector<RawEpisode>> ReadMinari(hid_t root, const std::string& source,
                                                   const std::vector<std::string>& members, const std::string& key) {
  std::vector<std::pair<int64_t, std::string>> groups;
  for (const std::string& m : members) {
    if (m.rfind("episode_", 0) != 0 || m.size() == 8) continue;
    const std::string digits = m.substr(8);
    if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }) || digits.size() > 15) continue;
    groups.emplace_back(std::stoll(digits), m);
  }
  std::sort(groups.begin(), groups.end());
  std::vector<RawEpisode> episodes;
  for (const auto& [id, name] : groups) {
    Handle g(H5Gopen2(root, name.c_str(), H5P_DEFAULT), H5Gclose);
    const std::string base = absl::StrCat(source, ":", name);
    if (!g.ok()) return absl::InvalidArgumentError(absl::StrCat(base, ": not a group"));
    RawEpisode e;
    e.label = base;
    e.observations_label = base + "/observations" + (key.empty() ? "" : "/" + key);
    e.actions_label = base + "/actions";
    e.rewards_label = base + "/rewards";
    absl::StatusOr<NumericArray> obs = ReadObservations(g.get(), base + "/observations", key);
    if (!obs.ok()) return obs.status();
    absl::StatusOr<NumericArray> acts = ReadArray(g.get(), "actions", e.actions_label);
    if (!acts.ok()) return acts.status();
    e.observations = std::move(*obs);
    e.actions = std::move(*acts);
    if (Exists(g.get(), "rewards")) {
      absl::StatusOr<NumericArray> rews = ReadArray(g.get(), "rewards", e.rewards_label);
      if (!rews.ok()) return rews.status();
      e.rewards = std::move(*rews);
    }
    std::optional<NumericArray> terminations;
    if (Exists(g.get(), "terminations")) {
      absl::StatusOr<NumericArray> t = ReadArray(g.get(), "terminations", base + "/terminations");
      if (!t.ok()) return t.status();
      terminations = std::move(*t);
    }
    absl::StatusOr<bool> terminated = LastFlag(terminations, e.actions.rows(), base + "/terminations");
    if (!terminated.ok()) return terminated.status();
    e.terminated = *terminated;
    episodes.push_back(std::move(e));
  }
  return episodes;
}

absl::StatusOr<std::vector<RawEpisode>> ReadD4rl(hid_t root, const std::string& source, const std::string& key) {
  absl::StatusOr<NumericArray> obs = ReadObservations(root, source + ":observations", key);
  if (!obs.ok()) return obs.status();
  absl::StatusOr<NumericArray> acts = ReadArray(root, "actions", source + ":actions");
  if (!acts.ok()) return acts.status();
  const int64_t n = acts->rows();
  if (obs->rows() != n) {
    return absl::InvalidArgumentError(absl::StrCat(source, ":observations: ", obs->rows(), " rows, ", source,
                                                   ":actions has ", n));
  }
  std::optional<NumericArray> rews, terminals, timeouts;
  for (auto [name, slot] : {std::pair{"rewards", &rews}, std::pair{"terminals", &terminals},
                            std::pair{"timeouts", &timeouts}}) {
    if (!Exists(root, name)) continue;
    const std::string label = absl::StrCat(source, ":", name);
    absl::StatusOr<NumericArray> a = ReadArray(root, name, label);
    if (!a.ok()) return a.status();
    if (a->rows() != n || a->cols() != 1) {
      return absl::InvalidArgumentError(absl::StrCat(label, ": shape (", a->rows(), ", ", a->cols(),
                                                     "), expected (", n, ",) like actions"));
    }
    *slot = std::move(*a);
  }
  std::vector<RawEpisode> episodes;
  int64_t begin = 0;
  for (int64_t i = 0; i < n; ++i) {
    const bool term = terminals.has_value() && terminals->values[i] != 0;
    const bool timeout = timeouts.has_value() && timeouts->values[i] != 0;
    if (!term && !timeout && i + 1 < n) continue;
    RawEpisode e;
    e.label = absl::StrCat(source, ":steps ", begin, "..", i);
    e.observations_label = source + ":observations" + (key.empty() ? "" : "/" + key);
    e.actions_label = source + ":actions";
    e.rewards_label = source + ":rewards";
    e.observations_offset = e.actions_offset = e.rewards_offset = begin;
    e.observations = obs->Rows(begin, i + 1);
    e.actions = acts->Rows(begin, i + 1);
    if (rews.has_value()) e.rewards = rews->Rows(begin, i + 1);
    e.terminated = term;
    episodes.push_back(std::move(e));
    begin = i + 1;
  }
  return episodes;
}

}  // namespace

absl::StatusOr<TrajectoryData> ReadHdf5Dataset(const std::string& given_path, const DatasetReadOptions& options) {
  SilenceHdf5();
  RegisterHdf5LzfFilter();
  std::error_code ec;
  std::optional<MinariMetadata> meta;
  std::string path = given_path;
  if (std::filesystem::is_directory(given_path, ec)) {
    absl::StatusOr<MinariMetadata> m = ReadMinariMetadata(given_path);
    if (!m.ok()) return m.status();
    meta = std::move(*m);
    path = meta->hdf5_path;
  }
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat(path, ": cannot open (no such file)"));
  }
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": not an HDF5 file (pass --format to read it as another format)"));
  }
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ": cannot be opened as HDF5 (truncated or damaged?)"));
  Handle root(H5Gopen2(file.get(), "/", H5P_DEFAULT), H5Gclose);
  if (!root.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ": no root group (damaged file?)"));
  const std::vector<std::string> members = MemberNames(root.get());
  const int64_t episode_groups = std::count_if(members.begin(), members.end(),
                                               [](const std::string& m) { return m.rfind("episode_", 0) == 0; });
  const bool minari = episode_groups > 0;
  const bool d4rl = Exists(root.get(), "observations");
  if (!minari && !d4rl) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": neither Minari's layout (episode_N groups) nor D4RL's (observations, actions, "
        "rewards, terminals, timeouts); top-level keys: [", absl::StrJoin(members, ", "), "]"));
  }
  const std::string& key = options.observation_key;
  // Minari >= 0.5 keeps the spaces in metadata.json, 0.4 in root attributes.
  auto space = [&](const std::optional<std::string>& declared, const char* field, const char* attr,
                   const char* size_attr, const std::string& space_key) -> absl::StatusOr<SpaceInfo> {
    if (declared.has_value()) return ParseSpace(*declared, absl::StrCat(meta->metadata_path, " (", field, ")"), space_key);
    return SpaceOf(root.get(), path, attr, size_attr, space_key);
  };
  absl::StatusOr<SpaceInfo> obs_space =
      space(meta ? meta->observation_space : std::nullopt, "observation_space", "observation_space", "num_states", key);
  if (!obs_space.ok()) return obs_space.status();
  absl::StatusOr<SpaceInfo> act_space =
      space(meta ? meta->action_space : std::nullopt, "action_space", "action_space", "num_actions", "");
  if (!act_space.ok()) return act_space.status();
  absl::StatusOr<std::optional<double>> gamma = NumberAttribute(root.get(), "gamma", path + ":@gamma");
  if (!gamma.ok()) return gamma.status();
  if (meta && meta->gamma.has_value()) *gamma = meta->gamma;
  if (meta && meta->total_episodes.has_value() && *meta->total_episodes != episode_groups) {
    return absl::InvalidArgumentError(absl::StrCat(meta->metadata_path, " (total_episodes): ", *meta->total_episodes,
                                                   ", but ", path, " holds ", episode_groups, " episode groups"));
  }
  absl::StatusOr<std::vector<RawEpisode>> episodes =
      minari ? ReadMinari(root.get(), path, members, key) : ReadD4rl(root.get(), path, key);
  if (!episodes.ok()) return episodes.status();
  if (meta && !meta->rewards_recorded) {
    for (RawEpisode& e : *episodes) e.rewards.reset();
  }
  return BuildDataset(std::move(*episodes), *obs_space, *act_space, options, path, gamma->value_or(0.0));
}

}  // namespace crirl::formats
