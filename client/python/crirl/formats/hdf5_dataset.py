"""Minari and D4RL HDF5 files (core/formats/hdf5_dataset.cc), with h5py
(python3-h5py)."""
from __future__ import annotations

import json
import os
from typing import List, Optional

import numpy as np

from crirl.formats.dataset import Dataset, FormatError, _fmt_double, _Options
from crirl.formats.episode_arrays import _build_dataset, _Raw, _Space


def _python_json(text: str):
    strict = text.replace("-Infinity", "null").replace("Infinity", "null").replace("NaN", "null")
    try:
        return json.loads(strict)
    except json.JSONDecodeError:
        return None


def _space_from_json(j, label: str, key: str) -> _Space:
    if not isinstance(j, dict) or not isinstance(j.get("type"), str):
        raise FormatError(f'{label}: not a serialised space (JSON with a "type")')
    kind = j["type"]
    if kind == "Dict" and isinstance(j.get("subspaces"), dict):
        names = ", ".join(sorted(j["subspaces"]))  # nlohmann's objects are sorted
        if not key:
            raise FormatError(f"{label}: a Dict space with keys [{names}]; crirl reads Discrete or Box spaces: "
                              "pick one key with --obs-key NAME")
        if key not in j["subspaces"]:
            raise FormatError(f"{label}: --obs-key {key} is not a key of the Dict space [{names}]")
        return _space_from_json(j["subspaces"][key], f"{label}[{key}]", "")
    if key:
        raise FormatError(f"{label}: --obs-key {key} applies to a Dict space, this is a {kind} space")
    if kind == "Discrete":
        n = j.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or n <= 0 or n > 2**31 - 1:
            raise FormatError(f'{label}: Discrete space without a valid "n"')
        start = j.get("start", 0)
        return _Space(discrete_n=n, discrete_start=start if isinstance(start, int) and not isinstance(start, bool)
                      else 0)
    if kind == "Box":
        return _Space(box=True)
    raise FormatError(f"{label}: a {kind} space; crirl reads Discrete or Box spaces")


def _parse_space(text: str, label: str, key: str = "") -> _Space:
    j = _python_json(text)
    if j is None:
        raise FormatError(f'{label}: not a serialised space (JSON with a "type")')
    return _space_from_json(j, label, key)


def _space_of(root, source, space_attr, size_attr, key="") -> _Space:
    label = f"{source}:@{space_attr}"
    if space_attr in root.attrs:
        v = root.attrs[space_attr]
        if isinstance(v, np.ndarray):
            if v.size != 1:
                raise FormatError(f"{label}: expected one string")
            v = v.ravel()[0]
        if isinstance(v, bytes):
            v = v.decode("utf-8", errors="replace")
        if not isinstance(v, str):
            raise FormatError(f"{label}: expected a string attribute")
        return _parse_space(v, label, key)
    size_label = f"{source}:@{size_attr}"
    if size_attr in root.attrs:
        n = _number_attr(root, size_attr, size_label)
        if not (1 <= n <= 2**31 - 1 and n == int(n)):
            raise FormatError(f"{size_label}: {_fmt_double(n)} is not a positive integer")
        return _Space(discrete_n=int(n))
    return _Space()


def _number_attr(root, name, label) -> float:
    v = np.asarray(root.attrs[name])
    if v.size != 1 or v.dtype.kind not in "iufb":
        raise FormatError(f"{label}: expected a number")
    return float(v.ravel()[0])


def _h5_array(h5py, loc, name, label) -> np.ndarray:
    if name not in loc:
        raise FormatError(f"{label}: missing")
    obj = loc[name]
    if isinstance(obj, h5py.Group):
        raise FormatError(f"{label}: a group with keys [{', '.join(obj.keys())}] (a nested Dict space); crirl "
                          "reads flat Box or Discrete arrays: pick one key with --obs-key NAME or flatten the "
                          "observations into one array first")
    if not isinstance(obj, h5py.Dataset):
        raise FormatError(f"{label}: not a dataset")
    if obj.ndim == 0 or obj.ndim > 2:
        raise FormatError(f"{label}: rank {obj.ndim} dataset; crirl reads one row per step (rank 1 or 2)")
    if obj.dtype.kind not in "iufb":
        kind = {"S": "string", "U": "string", "O": "string", "V": "compound"}.get(obj.dtype.kind, "unsupported")
        raise FormatError(f"{label}: {kind} data, expected numbers or booleans")
    try:
        return obj[()]
    except OSError:
        raise FormatError(f"{label}: {_read_failure(h5py, obj)}") from None


def _read_failure(h5py, dataset) -> str:
    """Why reading failed: a filter libhdf5 cannot decode, else damage (core's ReadFailure)."""
    plist = dataset.id.get_create_plist()
    for i in range(plist.get_nfilters()):
        code, _flags, _values, name = plist.get_filter(i)
        if not h5py.h5z.filter_avail(code):
            name = name.decode("utf-8", errors="replace") if isinstance(name, bytes) else str(name)
            named = f" ({name})" if name else ""
            return (f"compressed with HDF5 filter {code}{named}, which this libhdf5 cannot decode: install the "
                    "filter's plugin (HDF5_PLUGIN_PATH) or rewrite the file with gzip or no compression")
    return "cannot read the data (truncated file?)"


def _observations(h5py, loc, label, key) -> np.ndarray:
    """observations, or with `key` (--obs-key) observations/<key> of a Dict space's group (core's
    ReadObservations)."""
    if not key or "observations" not in loc:
        return _h5_array(h5py, loc, "observations", label)
    obj = loc["observations"]
    if not isinstance(obj, h5py.Group):
        raise FormatError(f"{label}: one array, not a Dict space's group; --obs-key {key} applies to Dict "
                          "observations")
    if key not in obj:
        raise FormatError(f"{label}: no key {key} (--obs-key); keys: [{', '.join(obj.keys())}]")
    return _h5_array(h5py, obj, key, f"{label}/{key}")


class _MinariMetadata:
    """A Minari dataset directory's data/metadata.json (core/formats/minari_metadata.h)."""

    def __init__(self, directory: str):
        data_dir = None
        for candidate in (directory, os.path.join(directory, "data")):
            if os.path.isfile(os.path.join(candidate, "metadata.json")) or \
                    os.path.isfile(os.path.join(candidate, "main_data.hdf5")):
                data_dir = candidate
                break
        if data_dir is None:
            raise FormatError(f"{directory}: a directory, but not a Minari dataset (no data/metadata.json or "
                              "data/main_data.hdf5)")
        self.hdf5_path = os.path.join(data_dir, "main_data.hdf5")
        self.metadata_path = ""
        self.observation_space = self.action_space = None
        self.total_episodes = self.total_steps = self.gamma = None
        self.rewards_recorded = True
        meta = os.path.join(data_dir, "metadata.json")
        if not os.path.isfile(meta):
            return  # Minari 0.4: root attributes
        self.metadata_path = meta
        with open(meta, "rb") as f:
            j = _python_json(f.read().decode("utf-8", errors="replace"))
        if not isinstance(j, dict):
            raise FormatError(f"{meta}: not a JSON object")
        if "data_format" in j and j["data_format"] != "hdf5":
            raise FormatError(f"{meta} (data_format): {_json_dump(j['data_format'])}; crirl reads Minari's hdf5 "
                              'storage (re-create the dataset with data_format="hdf5")')
        for name in ("observation_space", "action_space"):
            v = j.get(name)
            if v is not None and not isinstance(v, str):
                raise FormatError(f"{meta} ({name}): expected a serialised space (a JSON string)")
            setattr(self, name, v)
        for name in ("total_episodes", "total_steps"):
            v = j.get(name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
                raise FormatError(f"{meta} ({name}): {_json_dump(v)} is not a non-negative integer")
            setattr(self, name, v)
        g = j.get("gamma")
        if g is not None:
            if isinstance(g, bool) or not isinstance(g, (int, float)):
                raise FormatError(f"{meta} (gamma): {_json_dump(g)} is not a number")
            self.gamma = float(g)
        if isinstance(j.get("crirl_rewards"), bool):
            self.rewards_recorded = j["crirl_rewards"]


def _json_dump(v) -> str:
    """nlohmann's dump(): compact separators."""
    return json.dumps(v, separators=(",", ":"), ensure_ascii=False)


def _last_flag(flags: Optional[np.ndarray], steps: int, label: str) -> bool:
    if flags is None:
        return False
    cols = flags.shape[1] if flags.ndim == 2 else 1
    if flags.shape[0] != steps or cols != 1:
        raise FormatError(f"{label}: {flags.shape[0]} entries for {steps} steps")
    f = flags.reshape(-1)
    early = np.flatnonzero(f[:steps - 1] != 0)
    if early.size:
        raise FormatError(f"{label}[{int(early[0])}]: set before the episode's last step {steps - 1}")
    return bool(f[steps - 1] != 0)


def _read_hdf5(path, fmt, options: _Options) -> Dataset:
    try:
        import h5py  # python3-h5py
    except ImportError:
        raise ImportError("reading HDF5 needs h5py (Debian: python3-h5py)") from None
    meta = None
    if os.path.isdir(path):
        meta = _MinariMetadata(path)
        path = meta.hdf5_path
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: cannot open (no such file)")
    if not h5py.is_hdf5(path):
        raise FormatError(f"{path}: not an HDF5 file (pass --format to read it as another format)")
    try:
        h = h5py.File(path, "r")
    except OSError:
        raise FormatError(f"{path}: cannot be opened as HDF5 (truncated or damaged?)") from None
    key = options.observation_key
    with h:
        members = list(h.keys())
        episode_groups = sum(1 for m in members if m.startswith("episode_"))
        minari = episode_groups > 0
        d4rl = "observations" in h
        if not minari and not d4rl:
            raise FormatError(f"{path}: neither Minari's layout (episode_N groups) nor D4RL's (observations, "
                              f"actions, rewards, terminals, timeouts); top-level keys: [{', '.join(members)}]")

        def space(declared, field, attr, size_attr, space_key):
            if declared is not None:
                return _parse_space(declared, f"{meta.metadata_path} ({field})", space_key)
            return _space_of(h, path, attr, size_attr, space_key)

        obs_space = space(meta.observation_space if meta else None, "observation_space", "observation_space",
                          "num_states", key)
        act_space = space(meta.action_space if meta else None, "action_space", "action_space", "num_actions", "")
        gamma = _number_attr(h, "gamma", f"{path}:@gamma") if "gamma" in h.attrs else 0.0
        if meta is not None and meta.gamma is not None:
            gamma = meta.gamma
        if meta is not None and meta.total_episodes is not None and meta.total_episodes != episode_groups:
            raise FormatError(f"{meta.metadata_path} (total_episodes): {meta.total_episodes}, but {path} holds "
                              f"{episode_groups} episode groups")
        episodes = _read_minari(h5py, h, path, members, key) if minari else _read_d4rl(h5py, h, path, key)
    if meta is not None and not meta.rewards_recorded:
        for e in episodes:
            e.rewards = None
    return _build_dataset(episodes, obs_space, act_space, options, path, gamma)


def _read_minari(h5py, root, source, members, key="") -> List[_Raw]:
    groups = sorted((int(m[8:]), m) for m in members
                    if m.startswith("episode_") and len(m) > 8 and m[8:].isdigit() and len(m) - 8 <= 15)
    episodes = []
    for _, name in groups:
        base = f"{source}:{name}"
        g = root[name]
        if not isinstance(g, h5py.Group):
            raise FormatError(f"{base}: not a group")
        obs = _observations(h5py, g, base + "/observations", key)
        acts = _h5_array(h5py, g, "actions", base + "/actions")
        rews = _h5_array(h5py, g, "rewards", base + "/rewards") if "rewards" in g else None
        terms = _h5_array(h5py, g, "terminations", base + "/terminations") if "terminations" in g else None
        terminated = _last_flag(terms, acts.shape[0], base + "/terminations")
        episodes.append(_Raw(base, obs, acts, rews, terminated, base + "/observations" + (f"/{key}" if key else ""),
                             base + "/actions", base + "/rewards"))
    return episodes


def _read_d4rl(h5py, root, source, key="") -> List[_Raw]:
    obs = _observations(h5py, root, source + ":observations", key)
    acts = _h5_array(h5py, root, "actions", source + ":actions")
    n = acts.shape[0]
    if obs.shape[0] != n:
        raise FormatError(f"{source}:observations: {obs.shape[0]} rows, {source}:actions has {n}")
    extra = {}
    for name in ("rewards", "terminals", "timeouts"):
        if name not in root:
            continue
        label = f"{source}:{name}"
        a = _h5_array(h5py, root, name, label)
        cols = a.shape[1] if a.ndim == 2 else 1
        if a.shape[0] != n or cols != 1:
            raise FormatError(f"{label}: shape ({a.shape[0]}, {cols}), expected ({n},) like actions")
        extra[name] = a.reshape(-1)
    term = extra["terminals"] != 0 if "terminals" in extra else np.zeros(n, bool)
    timeout = extra["timeouts"] != 0 if "timeouts" in extra else np.zeros(n, bool)
    ends = np.flatnonzero(term | timeout)
    cuts = list(ends + 1)
    if not cuts or cuts[-1] != n:
        cuts.append(n)
    episodes, begin = [], 0
    for end in cuts:
        if end <= begin:
            continue
        rews = extra["rewards"][begin:end] if "rewards" in extra else None
        episodes.append(_Raw(f"{source}:steps {begin}..{end - 1}", obs[begin:end], acts[begin:end], rews,
                             bool(term[end - 1]), source + ":observations" + (f"/{key}" if key else ""),
                             source + ":actions", source + ":rewards",
                             begin, begin, begin))
        begin = end
    return episodes
