"""Minari and D4RL HDF5 files (core/formats/hdf5_dataset.cc), with h5py
(python3-h5py)."""
from __future__ import annotations

import json
from typing import List, Optional

import numpy as np

from crirl.formats.dataset import Dataset, FormatError, _fmt_double, _Options
from crirl.formats.episode_arrays import _build_dataset, _Raw, _Space


def _parse_space(text: str, label: str) -> _Space:
    strict = text.replace("-Infinity", "null").replace("Infinity", "null").replace("NaN", "null")
    try:
        j = json.loads(strict)
    except json.JSONDecodeError:
        j = None
    if not isinstance(j, dict) or not isinstance(j.get("type"), str):
        raise FormatError(f'{label}: not a serialised space (JSON with a "type")')
    kind = j["type"]
    if kind == "Discrete":
        n = j.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or n <= 0 or n > 2**31 - 1:
            raise FormatError(f'{label}: Discrete space without a valid "n"')
        start = j.get("start", 0)
        return _Space(discrete_n=n, discrete_start=start if isinstance(start, int) and not isinstance(start, bool)
                      else 0)
    if kind == "Box":
        return _Space(box=True)
    keys = ""
    if kind == "Dict" and isinstance(j.get("subspaces"), dict):
        keys = f" with keys [{', '.join(sorted(j['subspaces']))}]"  # nlohmann's objects are sorted
    raise FormatError(f"{label}: a {kind} space{keys}; crirl reads Discrete or Box spaces")


def _space_of(root, source, space_attr, size_attr) -> _Space:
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
        return _parse_space(v, label)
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
                          "reads flat Box or Discrete arrays: flatten the observations into one array first")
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
    if not h5py.is_hdf5(path):
        raise FormatError(f"{path}: not an HDF5 file (pass --format to read it as another format)")
    try:
        h = h5py.File(path, "r")
    except OSError:
        raise FormatError(f"{path}: cannot be opened as HDF5 (truncated or damaged?)") from None
    with h:
        members = list(h.keys())
        minari = any(m.startswith("episode_") for m in members)
        d4rl = "observations" in h
        if not minari and not d4rl:
            raise FormatError(f"{path}: neither Minari's layout (episode_N groups) nor D4RL's (observations, "
                              f"actions, rewards, terminals, timeouts); top-level keys: [{', '.join(members)}]")
        obs_space = _space_of(h, path, "observation_space", "num_states")
        act_space = _space_of(h, path, "action_space", "num_actions")
        gamma = _number_attr(h, "gamma", f"{path}:@gamma") if "gamma" in h.attrs else 0.0
        episodes = _read_minari(h5py, h, path, members) if minari else _read_d4rl(h5py, h, path)
    return _build_dataset(episodes, obs_space, act_space, options, path, gamma)


def _read_minari(h5py, root, source, members) -> List[_Raw]:
    groups = sorted((int(m[8:]), m) for m in members
                    if m.startswith("episode_") and len(m) > 8 and m[8:].isdigit() and len(m) - 8 <= 15)
    episodes = []
    for _, name in groups:
        base = f"{source}:{name}"
        g = root[name]
        if not isinstance(g, h5py.Group):
            raise FormatError(f"{base}: not a group")
        obs = _h5_array(h5py, g, "observations", base + "/observations")
        acts = _h5_array(h5py, g, "actions", base + "/actions")
        rews = _h5_array(h5py, g, "rewards", base + "/rewards") if "rewards" in g else None
        terms = _h5_array(h5py, g, "terminations", base + "/terminations") if "terminations" in g else None
        terminated = _last_flag(terms, acts.shape[0], base + "/terminations")
        episodes.append(_Raw(base, obs, acts, rews, terminated, base + "/observations", base + "/actions",
                             base + "/rewards"))
    return episodes


def _read_d4rl(h5py, root, source) -> List[_Raw]:
    obs = _h5_array(h5py, root, "observations", source + ":observations")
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
                             bool(term[end - 1]), source + ":observations", source + ":actions", source + ":rewards",
                             begin, begin, begin))
        begin = end
    return episodes
