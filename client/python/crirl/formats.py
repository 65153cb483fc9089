"""Demonstrations as numpy arrays, read from the formats crirl's CLI reads
(docs/file-formats.md): crirl CSV / TSV (with column renames), Minari and
D4RL HDF5 (h5py, optional), imitation's npz and JSONL, plus the state
features CSV. Each reader is a port of its C++ counterpart in core/formats
(the reference): the same files are accepted and refused, with the same
messages, raised as FormatError (a ValueError). tests/python/bad_files.py
is one table of files that tests/python/test_formats.py reads both ways.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np


class FormatError(ValueError):
    """A file that does not hold what its format says; the message names the
    file, the key or column and the index."""


@dataclass
class Dataset:
    """Expert episodes. Finite data: states[i], actions[i] are int64 arrays of
    shape (T_i,). Continuous data: float64 arrays of shape (T_i, d) and
    (T_i, m). rewards is None or one float64 array (T_i,) per episode."""

    states: List[np.ndarray]
    actions: List[np.ndarray]
    rewards: Optional[List[np.ndarray]] = None
    terminated: List[bool] = field(default_factory=list)
    num_states: int = 0
    num_actions: int = 0
    gamma: float = 0.99

    def __post_init__(self):
        if not self.terminated:
            self.terminated = [False] * len(self.states)
        if not (len(self.states) == len(self.actions) == len(self.terminated)):
            raise FormatError("states, actions and terminated need one entry per episode")
        if self.rewards is not None and len(self.rewards) != len(self.states):
            raise FormatError("rewards need one entry per episode")
        for i, (s, a) in enumerate(zip(self.states, self.actions)):
            if len(s) != len(a) or len(s) == 0:
                raise FormatError(f"episode {i}: {len(s)} states, {len(a)} actions")

    @property
    def finite(self) -> bool:
        """True for finite data (1-D integer state arrays)."""
        return np.asarray(self.states[0]).ndim == 1

    @property
    def num_steps(self) -> int:
        """Steps over all episodes."""
        return int(sum(len(a) for a in self.actions))

    @classmethod
    def from_arrays(cls, states, actions, episode_lengths=None, episode_ids=None, rewards=None,
                    terminated=None, **kwargs) -> "Dataset":
        """Splits flat per-step arrays into episodes, by lengths or by an
        episode id per step (contiguous). Integer 1-D states/actions give
        finite data, 2-D real arrays continuous data."""
        states, actions = np.asarray(states), np.asarray(actions)
        if episode_lengths is None:
            if episode_ids is None:
                episode_lengths = [len(actions)]
            else:
                ids = np.asarray(episode_ids)
                cuts = np.flatnonzero(ids[1:] != ids[:-1]) + 1
                episode_lengths = np.diff(np.concatenate([[0], cuts, [len(ids)]]))
        splits = np.cumsum(episode_lengths)[:-1]
        finite = states.ndim == 1 and np.issubdtype(states.dtype, np.integer)
        conv = (lambda x: x.astype(np.int64)) if finite else (lambda x: np.asarray(x, np.float64).reshape(len(x), -1))
        return cls(states=[conv(x) for x in np.split(states, splits)],
                   actions=[conv(x) for x in np.split(actions, splits)],
                   rewards=None if rewards is None else [x.astype(np.float64) for x in np.split(np.asarray(rewards), splits)],
                   terminated=list(terminated) if terminated is not None else [False] * len(episode_lengths),
                   **kwargs)




# ---------------------------------------------------------------------------
# read(): the dispatch of core/formats/dataset_reader.cc.

_FORMAT_NAMES = {"auto": "auto", "": "auto", "csv": "csv", "tsv": "tsv", "hdf5": "hdf5", "h5": "hdf5",
                 "minari": "hdf5", "d4rl": "hdf5", "npz": "npz", "imitation": "npz", "jsonl": "jsonl",
                 "ndjson": "jsonl"}
_EXTENSIONS = {".csv": "csv", ".txt": "csv", ".tsv": "tsv", ".tab": "tsv", ".h5": "hdf5", ".hdf5": "hdf5",
               ".hdf": "hdf5", ".he5": "hdf5", ".npz": "npz", ".jsonl": "jsonl", ".ndjson": "jsonl",
               ".json": "jsonl"}


def _format_of(path: str, fmt: Optional[str]) -> str:
    if fmt is not None:
        name = fmt.lower()
        if name not in _FORMAT_NAMES:
            raise FormatError(f'--format: "{name}" is not one of auto, csv, tsv, hdf5, npz, jsonl')
        if _FORMAT_NAMES[name] != "auto":
            return _FORMAT_NAMES[name]
    ext = os.path.splitext(path)[1].lower()
    if ext not in _EXTENSIONS:
        raise FormatError(f'{path}: cannot tell the format from the extension "{ext}"; '
                          "pass --format csv|tsv|hdf5|npz|jsonl")
    return _EXTENSIONS[ext]


def read(path: str, format: Optional[str] = None, columns: Optional[Dict[str, str]] = None,
         num_states: int = 0, num_actions: int = 0, gamma: Optional[float] = None,
         kind: str = "auto") -> Dataset:
    """Reads a dataset as the CLI's readers do (core/formats/dataset_reader.h),
    accepting and refusing the same files with the same messages
    ("file:line:column (field): what", "file:episode_3/actions[7]: what"):
    crirl.FormatError (a ValueError) for a malformed file,
    FileNotFoundError for a missing one.

    format: auto (by extension) | csv | tsv | hdf5 | npz | jsonl. columns
    maps crirl fields to the file's names ({"state": "observation"}; the
    field "-" drops a column: {"-": "truncated"}) for CSV, TSV and JSONL.
    num_states / num_actions: finite sizes (0 = the file's, else max id +
    1; when both are known they must agree). gamma: 0/None keeps the file's
    or 0.99. kind: auto | finite | continuous (--kind)."""
    fmt = _format_of(path, format)
    if kind not in ("auto", "finite", "continuous"):
        raise ValueError(f"kind: {kind!r} is not one of auto, finite, continuous")
    columns = dict(columns or {})
    if columns and fmt in ("hdf5", "npz"):
        field, name = next(iter(columns.items()))
        raise FormatError(f"--column {field}={name}: {fmt} files have fixed keys; "
                          "--column applies to csv, tsv and jsonl")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: cannot open (no such file)")
    options = _Options(num_states=num_states or 0, num_actions=num_actions or 0, gamma=gamma or 0.0,
                       kind=kind, columns=columns)
    reader = {"csv": _read_csv, "tsv": _read_csv, "hdf5": _read_hdf5, "npz": _read_npz, "jsonl": _read_jsonl}
    d = reader[fmt](path, fmt, options)
    if kind == "finite" and not d.finite:
        raise FormatError(f"{path}: continuous data, but --kind finite")
    return d


@dataclass
class _Options:
    num_states: int
    num_actions: int
    gamma: float
    kind: str
    columns: Dict[str, str]


def _fmt_double(v: float) -> str:
    """FormatDouble of episode_arrays.cc: shortest round trip, "nan", "inf"."""
    v = float(v)
    if np.isnan(v):
        return "nan"
    if np.isinf(v):
        return "inf" if v > 0 else "-inf"
    r = repr(v)
    return r[:-2] if r.endswith(".0") else r


def _fmt_g(v: float) -> str:
    """absl::StrCat's form of a double (6 significant digits)."""
    return f"{float(v):g}"


def _check_gamma(source, gamma):
    if not (0.0 < gamma <= 1.0):
        raise FormatError(f"{source}: gamma: {_fmt_g(gamma)} is outside (0, 1]")


# ---------------------------------------------------------------------------
# CSV and TSV (dataset_reader.cc NormaliseCsv, csv.cc, continuous_csv.cc).

def _normalise_csv(path: str, tsv: bool, options: _Options) -> List[str]:
    """The file's physical lines rewritten into crirl's CSV, line for line."""
    with open(path, "rb") as f:
        text = f.read().decode("utf-8", errors="replace")
    lines = text.split("\n")
    if not tsv and not options.columns and options.kind != "continuous":
        first = next((l.lstrip("\ufeff").strip() for l in lines if l.lstrip("\ufeff").strip()
                      and not l.lstrip("\ufeff").strip().startswith("#")), "")
        if not first.startswith(","):
            return lines
    sep = "\t" if tsv else ","
    to_field = {name: fld for fld, name in options.columns.items()}
    keep: List[bool] = []
    header_done = False
    for i, line in enumerate(lines):
        bom = ""
        view = line
        if i == 0 and view.startswith("\ufeff"):
            bom, view = "\ufeff", view[1:]
        if not view.strip() or view.strip().startswith("#"):
            continue
        cr = ""
        if view.endswith("\r"):
            cr, view = "\r", view[:-1]
        if tsv and "," in view:
            raise FormatError(f"{path}:{i + 1}: a comma in a tab-separated file")
        fields = view.split(sep)
        if not header_done:
            header_done = True
            keep = [True] * len(fields)
            unused = list(options.columns.values())
            for c, raw in enumerate(fields):
                name = raw.strip()
                if c == 0 and name == "":
                    keep[c] = False
                elif name in to_field:
                    unused = [u for u in unused if u != name]
                    if to_field[name] == "-":
                        keep[c] = False
                    else:
                        name = to_field[name]
                else:
                    for fld, prefix in options.columns.items():
                        rest = name[len(prefix) + 1:]
                        if fld in ("state", "action") and name.startswith(prefix + "_") and rest.isdigit():
                            unused = [u for u in unused if u != prefix]
                            name = fld + name[len(prefix):]
                            break
                if options.kind == "continuous" and name in ("state", "action"):
                    name += "_0"
                fields[c] = name
            if unused:
                raise FormatError(f"{path}: --column names [{', '.join(unused)}], which the header does not have")
        lines[i] = bom + ",".join(f for c, f in enumerate(fields) if c >= len(keep) or keep[c]) + cr
    return lines


def _content_lines(lines: List[str]):
    """LineReader: (1-based physical line, trimmed text) of content lines."""
    for number, line in enumerate(lines, 1):
        if number == 1 and line.startswith("\ufeff"):
            line = line[1:]
        line = line.strip(" \t\r\n\f\v")
        if line and not line.startswith("#"):
            yield number, line


class _Grouper:
    """EpisodeGrouper of csv_episodes.h."""

    def __init__(self, source, names, episode_col, t_col, done_col):
        self.source, self.names = source, names
        self.episode_col, self.t_col, self.done_col = episode_col, t_col, done_col
        self.finished: Dict[int, int] = {}
        self.first = True
        self.current_id = 0
        self.previous_line = 0
        self.previous_done = False
        self.expected_t = 0

    def error_at(self, line, col, what) -> FormatError:
        return _field_error(self.source, line, col, self.names[col], what)

    def split_row(self, line, text):
        fields = _split(text)
        n = len(self.names)
        if len(fields) < n:
            raise _field_error(self.source, line, len(fields), self.names[len(fields)],
                               f"missing field: the row has {len(fields)} fields but the header has {n}")
        if len(fields) > n:
            raise _field_error(self.source, line, n, "",
                               f"extra field: the row has {len(fields)} fields but the header has {n}")
        try:
            episode = _parse_int64(fields[self.episode_col])
        except ValueError as e:
            raise self.error_at(line, self.episode_col, str(e)) from None
        try:
            t = _parse_int32(fields[self.t_col])
        except ValueError as e:
            raise self.error_at(line, self.t_col, str(e)) from None
        return fields, episode, t

    def parse_done(self, line, fields) -> bool:
        if self.done_col < 0:
            return False
        text = fields[self.done_col]
        try:
            value = _parse_int64(text)
        except ValueError:
            value = None
        if value not in (0, 1):
            raise self.error_at(line, self.done_col, f"{_quote(text)} is not 0 or 1")
        return value == 1

    def add(self, line, episode, t, done) -> bool:
        new = self.first or episode != self.current_id
        if new:
            if episode in self.finished:
                raise self.error_at(line, self.episode_col,
                                    f"episode {episode} reappears after episode {self.current_id}; the rows of an "
                                    f"episode must be contiguous (episode {episode} ended on line "
                                    f"{self.finished[episode]})")
            if not self.first:
                self.finished[self.current_id] = self.previous_line
            self.first = False
            self.current_id = episode
            self.expected_t = 0
        elif self.previous_done:
            raise self.error_at(self.previous_line, self.done_col,
                                f"done = 1 on a row that is not the last of episode {episode} "
                                f"(line {line} continues the episode)")
        if t != self.expected_t:
            raise self.error_at(line, self.t_col, f"expected t = {self.expected_t} in episode {episode}"
                                f"{' (its first row)' if new else ''}, got {t}")
        self.expected_t += 1
        self.previous_done = done
        self.previous_line = line
        return new


def _parse_int64(text: str) -> int:
    import re
    digits = text[1:] if len(text) > 1 and text[0] == "+" and text[1] != "-" else text
    if not re.match(r"-?[0-9]+\Z", digits):
        raise ValueError(f"{_quote(text)} is not an integer")
    v = int(digits)
    if not -2**63 <= v < 2**63:
        raise ValueError(f"{_quote(text)} is out of range for an integer")
    return v


_FINITE_COLUMNS = ("episode", "t", "state", "action", "reward", "done")


def _read_csv(path, fmt, options: _Options) -> Dataset:
    lines = _normalise_csv(path, fmt == "tsv", options)
    content = _content_lines(lines)
    first = next(content, None)
    if first is None:
        raise FormatError(f"{path}: no data rows (the file is empty)")
    header_line, header_text = first
    names = _split(header_text)
    continuous = any(n.startswith("state_") or n.startswith("action_") for n in names)
    if continuous:
        if options.kind == "finite":
            raise FormatError(f"{path}: continuous columns (state_0..), but --kind finite")
        return _read_continuous_csv(path, header_line, names, content, options)
    return _read_finite_csv(path, header_line, names, content, options)


def _read_finite_csv(path, header_line, names, content, options: _Options) -> Dataset:
    position = {}
    for i, name in enumerate(names):
        if not name:
            raise _field_error(path, header_line, i, "", "empty column name in the header")
        if name not in _FINITE_COLUMNS:
            raise _field_error(path, header_line, i, name,
                               f"unknown column {_quote(name)}; the columns are episode, t, state, action and "
                               "optionally reward, done"
                               + (" (the first row must be the header)" if _looks_numeric(name) else ""))
        if name in position:
            raise _field_error(path, header_line, i, name,
                               f"duplicate column {_quote(name)} (also column {position[name] + 1})")
        position[name] = i
    for required in ("episode", "t", "state", "action"):
        if required not in position:
            raise _field_error(path, header_line, 0, "", f'the header is missing the required column "{required}" '
                               "(required: episode, t, state, action)")
    grouper = _Grouper(path, names, position["episode"], position["t"], position.get("done", -1))
    sc, ac, rc = position["state"], position["action"], position.get("reward", -1)
    states: List[List[int]] = []
    actions: List[List[int]] = []
    rewards: List[List[float]] = []
    terminated: List[bool] = []
    for line, text in content:
        fields, episode, t = grouper.split_row(line, text)
        try:
            s = _parse_int32(fields[sc])
        except ValueError as e:
            raise grouper.error_at(line, sc, str(e)) from None
        try:
            a = _parse_int32(fields[ac])
        except ValueError as e:
            raise grouper.error_at(line, ac, str(e)) from None
        r = 0.0
        if rc >= 0:
            try:
                r = _parse_finite(fields[rc])
            except ValueError as e:
                raise grouper.error_at(line, rc, str(e)) from None
        done = grouper.parse_done(line, fields)
        for col, value, size, size_name in ((sc, s, options.num_states, "num_states"),
                                            (ac, a, options.num_actions, "num_actions")):
            if value < 0:
                raise grouper.error_at(line, col, f"{value} is negative")
            if size > 0 and value >= size:
                raise grouper.error_at(line, col, f"{value} is out of range [0, {size}) ({size_name} = {size})")
        if grouper.add(line, episode, t, done):
            states.append([])
            actions.append([])
            rewards.append([])
            terminated.append(False)
        states[-1].append(s)
        actions[-1].append(a)
        rewards[-1].append(r)
        terminated[-1] = done
    if not states:
        raise FormatError(f"{path}: no data rows (only a header)")
    gamma = options.gamma or 0.99
    _check_gamma(path, gamma)
    return Dataset(states=[np.array(x, dtype=np.int64) for x in states],
                   actions=[np.array(x, dtype=np.int64) for x in actions],
                   rewards=[np.array(x, dtype=np.float64) for x in rewards] if rc >= 0 else None,
                   terminated=terminated, num_states=options.num_states, num_actions=options.num_actions,
                   gamma=gamma)


_CONTINUOUS_COLUMNS = "episode, t, state_0.., action_0.. and optionally reward, done"


def _column_index(suffix: str) -> Optional[int]:
    if not suffix or len(suffix) > 9 or (len(suffix) > 1 and suffix[0] == "0") or not suffix.isdigit():
        return None
    return int(suffix)


def _read_continuous_csv(path, line, names, content, options: _Options) -> Dataset:
    scalar: Dict[str, int] = {}
    families: Dict[str, Dict[int, int]] = {"state": {}, "action": {}}
    for i, name in enumerate(names):
        if not name:
            raise _field_error(path, line, i, "", "empty column name in the header")
        if name in ("episode", "t", "reward", "done"):
            if name in scalar:
                raise _field_error(path, line, i, name,
                                   f"duplicate column {_quote(name)} (also column {scalar[name] + 1})")
            scalar[name] = i
            continue
        family = "state" if name.startswith("state_") else "action" if name.startswith("action_") else None
        if family:
            index = _column_index(name[len(family) + 1:])
            if index is None:
                raise _field_error(path, line, i, name,
                                   f'bad column name {_quote(name)}: the index after "{family}_" must be a decimal '
                                   "integer without leading zeros")
            if index in families[family]:
                raise _field_error(path, line, i, name,
                                   f"duplicate column {_quote(name)} (also column {families[family][index] + 1})")
            families[family][index] = i
            continue
        hint = ""
        if name in ("state", "action"):
            hint = (' ("state" and "action" are the finite format\'s columns; continuous data has '
                    "state_0, state_1, ... and action_0, action_1, ...)")
        elif _looks_numeric(name):
            hint = " (the first row must be the header)"
        raise _field_error(path, line, i, name,
                           f"unknown column {_quote(name)}; the columns are {_CONTINUOUS_COLUMNS}{hint}")
    for required in ("episode", "t"):
        if required not in scalar:
            raise _field_error(path, line, 0, "", f'the header is missing the required column "{required}" '
                               f"(required: {_CONTINUOUS_COLUMNS})")
    cols = {}
    for family in ("state", "action"):
        by_index = families[family]
        if not by_index:
            raise _field_error(path, line, 0, "",
                               f"the header has no {family} columns ({family}_0, {family}_1, ...)")
        for i in range(len(by_index)):
            if i not in by_index:
                above = min(k for k in by_index if k > i)
                raise _field_error(path, line, by_index[above], f"{family}_{above}",
                                   f"{family}_{above} without {family}_{i}: the {family} columns must be numbered "
                                   "0, 1, 2, ... without gaps")
        cols[family] = [by_index[i] for i in range(len(by_index))]
    grouper = _Grouper(path, names, scalar["episode"], scalar["t"], scalar.get("done", -1))
    rc = scalar.get("reward", -1)
    episodes: List[List[List[float]]] = []
    terminated: List[bool] = []
    for row_line, text in content:
        fields, episode, t = grouper.split_row(row_line, text)
        done = grouper.parse_done(row_line, fields)
        if grouper.add(row_line, episode, t, done):
            episodes.append([])
            terminated.append(False)
        values = []
        for col in cols["state"] + cols["action"] + ([rc] if rc >= 0 else []):
            try:
                values.append(_parse_finite(fields[col]))
            except ValueError as e:
                raise grouper.error_at(row_line, col, str(e)) from None
        episodes[-1].append(values)
        terminated[-1] = done
    if not episodes:
        raise FormatError(f"{path}: no data rows (only a header)")
    gamma = options.gamma or 0.99
    _check_gamma(path, gamma)
    ds, da = len(cols["state"]), len(cols["action"])
    arrays = [np.array(e, dtype=np.float64) for e in episodes]
    return Dataset(states=[x[:, :ds] for x in arrays], actions=[x[:, ds:ds + da] for x in arrays],
                   rewards=[x[:, ds + da] for x in arrays] if rc >= 0 else None, terminated=terminated,
                   gamma=gamma)


# ---------------------------------------------------------------------------
# Array formats: the format-neutral middle of core/formats/episode_arrays.cc.

@dataclass
class _Raw:
    """RawEpisode: arrays as the file typed them (integral = integer or bool)."""

    label: str
    observations: np.ndarray
    actions: np.ndarray
    rewards: Optional[np.ndarray]
    terminated: bool
    observations_label: str
    actions_label: str
    rewards_label: str
    observations_offset: int = 0
    actions_offset: int = 0
    rewards_offset: int = 0


@dataclass
class _Space:
    discrete_n: Optional[int] = None
    discrete_start: int = 0
    box: bool = False


def _integral(a: np.ndarray) -> bool:
    return a.dtype.kind in "iub"


def _integral_column(a: np.ndarray) -> bool:
    return _integral(a) and (a.ndim == 1 or (a.ndim == 2 and a.shape[1] == 1))


def _kind_of(space: _Space, episodes, observations: bool) -> str:
    if space.discrete_n is not None:
        return "discrete"
    if space.box:
        return "box"
    for e in episodes:
        if not _integral_column(e.observations if observations else e.actions):
            return "box"
    return "discrete"


def _steps_of(e: _Raw) -> int:
    t = e.actions.shape[0]
    if t == 0:
        raise FormatError(f"{e.actions_label}: empty episode")
    if e.observations.shape[0] not in (t, t + 1):
        raise FormatError(f"{e.observations_label}: {e.observations.shape[0]} rows for {t} actions "
                          f"({e.actions_label}); expected {t} or {t + 1}")
    if e.rewards is not None:
        if e.rewards.shape[0] != t:
            raise FormatError(f"{e.rewards_label}: {e.rewards.shape[0]} rows for {t} actions")
        cols = e.rewards.shape[1] if e.rewards.ndim == 2 else 1
        if cols != 1:
            raise FormatError(f"{e.rewards_label}: {cols} columns, expected 1")
    return t


def _ids(a: np.ndarray, t: int, offset: int, start: int, size: int, label: str, what: str) -> np.ndarray:
    v = a.reshape(a.shape[0], -1)[:t, 0].astype(np.float64)
    bad = ~(np.isfinite(v) & (v == np.floor(v)))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise FormatError(f"{label}[{i + offset}]: {_fmt_double(v[i])} is not an integer {what} id")
    ids = v - float(start)
    limit = float(size) if size > 0 else float(2**31 - 1)
    bad = (ids < 0) | (ids >= limit)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        where = f" is out of range [{start}, {start + size})" if size > 0 else " is negative or too large"
        raise FormatError(f"{label}[{i + offset}]: {what} {_fmt_double(v[i])}{where}")
    return ids.astype(np.int64)


def _check_finite(a: np.ndarray, t: int, offset: int, label: str):
    x = np.asarray(a[:t], dtype=np.float64)
    bad = ~np.isfinite(x)
    if bad.any():
        flat = int(np.flatnonzero(bad.ravel())[0])
        if x.ndim == 2:
            r, c = divmod(flat, x.shape[1])
            raise FormatError(f"{label}[{r + offset}][{c}]: {_fmt_double(x[r, c])} is not finite")
        raise FormatError(f"{label}[{flat + offset}]: {_fmt_double(x.ravel()[flat])} is not finite")


def _resolve_size(given: int, space: _Space, source: str, flag: str) -> int:
    if given > 0 and space.discrete_n is not None and space.discrete_n != given:
        raise FormatError(f"{source}: the file declares {space.discrete_n} {flag[6:]}, {flag} says {given}")
    if given > 0:
        return given
    return space.discrete_n or 0


def _build_dataset(episodes: List[_Raw], obs_space: _Space, act_space: _Space, options: _Options,
                   source: str, file_gamma: float = 0.0) -> Dataset:
    """BuildDataset of episode_arrays.cc, message for message."""
    if not episodes:
        raise FormatError(f"{source}: no episodes")
    for e in episodes:
        for a, label in ((e.observations, e.observations_label), (e.actions, e.actions_label),
                         (e.rewards, e.rewards_label)):
            if a is not None and (a.ndim == 0 or a.ndim > 2):
                raise FormatError(f"{label}: rank {a.ndim} array; crirl reads one row per step (rank 1 or 2: "
                                  "flatten image or nested observations first)")
    all_rewards = all(e.rewards is not None for e in episodes)
    gamma = options.gamma if options.gamma > 0 else (file_gamma if file_gamma > 0 else 0.99)
    obs_kind = _kind_of(obs_space, episodes, True)
    act_kind = _kind_of(act_space, episodes, False)
    finite = obs_kind == "discrete" and act_kind == "discrete"
    if options.kind == "continuous":
        finite = False
    if options.kind == "finite" and not finite:
        raise FormatError(f"{source}: --kind finite needs integer (Discrete) observations and actions; the "
                          f"{'observations' if obs_kind == 'box' else 'actions'} are real-valued (Box)")
    if not finite and options.kind == "auto" and obs_kind != act_kind:
        raise FormatError(f"{source}: {'Box' if obs_kind == 'box' else 'Discrete'} observations with "
                          f"{'Box' if act_kind == 'box' else 'Discrete'} actions; crirl takes finite data (both "
                          "Discrete) or continuous data (both Box; force it with --kind continuous)")
    if finite:
        ns = _resolve_size(options.num_states, obs_space, source, "--num-states")
        na = _resolve_size(options.num_actions, act_space, source, "--num-actions")
        states, actions, rewards = [], [], []
        for e in episodes:
            t = _steps_of(e)
            if not _integral_column(e.observations) or not _integral_column(e.actions):
                obs = not _integral_column(e.observations)
                a = e.observations if obs else e.actions
                shape = f"({a.shape[0]}, {a.shape[1]})" if a.ndim == 2 else f"({a.shape[0]},)"
                raise FormatError(f"{e.observations_label if obs else e.actions_label}: "
                                  f"{'' if _integral(a) else 'real-valued '}array of shape {shape} where the "
                                  "Discrete space needs one integer id per step")
            s = _ids(e.observations, t, e.observations_offset, obs_space.discrete_start, ns,
                     e.observations_label, "state")
            # C++ checks state then action per step: report the earlier step first.
            try:
                a = _ids(e.actions, t, e.actions_offset, act_space.discrete_start, na, e.actions_label, "action")
            except FormatError:
                raise
            states.append(s)
            actions.append(a)
            if all_rewards:
                _check_finite(e.rewards.reshape(e.rewards.shape[0], -1)[:, 0], t, e.rewards_offset, e.rewards_label)
                rewards.append(np.asarray(e.rewards.reshape(-1)[:t], dtype=np.float64))
        _check_gamma(source, gamma)
        return Dataset(states=states, actions=actions, rewards=rewards if all_rewards else None,
                       terminated=[bool(e.terminated) for e in episodes], num_states=ns, num_actions=na, gamma=gamma)
    first = episodes[0]
    ds = first.observations.shape[1] if first.observations.ndim == 2 else 1
    da = first.actions.shape[1] if first.actions.ndim == 2 else 1
    states, actions, rewards = [], [], []
    for e in episodes:
        t = _steps_of(e)
        o = e.observations.reshape(e.observations.shape[0], -1)
        a = e.actions.reshape(e.actions.shape[0], -1)
        if o.shape[1] != ds or a.shape[1] != da:
            obs = o.shape[1] != ds
            raise FormatError(f"{e.observations_label if obs else e.actions_label}: "
                              f"{o.shape[1] if obs else a.shape[1]} columns, the first episode has {ds if obs else da}")
        _check_finite(e.observations if e.observations.ndim == 2 else o[:, 0], t, e.observations_offset,
                      e.observations_label)
        _check_finite(e.actions if e.actions.ndim == 2 else a[:, 0], t, e.actions_offset, e.actions_label)
        states.append(np.asarray(o[:t], dtype=np.float64))
        actions.append(np.asarray(a[:t], dtype=np.float64))
        if all_rewards:
            _check_finite(e.rewards.reshape(e.rewards.shape[0], -1)[:, 0], t, e.rewards_offset, e.rewards_label)
            rewards.append(np.asarray(e.rewards.reshape(-1)[:t], dtype=np.float64))
    _check_gamma(source, gamma)
    return Dataset(states=states, actions=actions, rewards=rewards if all_rewards else None,
                   terminated=[bool(e.terminated) for e in episodes], gamma=gamma)


# ---------------------------------------------------------------------------
# HDF5: Minari and D4RL (hdf5_dataset.cc).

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
        raise FormatError(f"{label}: cannot read the data (truncated file?)") from None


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


# ---------------------------------------------------------------------------
# imitation's npz (npz_dataset.cc).

def _read_npz(path, fmt, options: _Options) -> Dataset:
    import zipfile
    if not zipfile.is_zipfile(path):
        raise FormatError(f"{path}: not a readable .npz (zip) archive: Not a zip archive")
    try:
        z = np.load(path, allow_pickle=False)
    except (zipfile.BadZipFile, ValueError, OSError) as e:
        raise FormatError(f"{path}: not a readable .npz (zip) archive: {e}") from None
    if not hasattr(z, "files"):
        raise FormatError(f"{path}: not a readable .npz (zip) archive: a single .npy array")
    with z:
        arrays = {}
        for key in ("obs", "acts", "indices", "terminal", "rews"):
            if key in z.files:
                try:
                    arrays[key] = z[key]
                except ValueError as e:  # object arrays need pickle
                    raise FormatError(f"{path}:{key}.npy: {e}") from None
        for key in ("obs", "acts", "indices", "terminal"):
            if key not in arrays:
                raise FormatError(f"{path}: missing {key}.npy; imitation's layout has obs, acts, infos, terminal, "
                                  f"rews, indices (the archive holds [{', '.join(k + '.npy' for k in z.files)}])")
    obs, acts, indices, terminal = arrays["obs"], arrays["acts"], arrays["indices"], arrays["terminal"]
    rews = arrays.get("rews")
    num_traj = indices.shape[0] + 1
    if terminal.shape[0] != num_traj:
        raise FormatError(f"{path}:terminal.npy: {terminal.shape[0]} entries for {num_traj} trajectories "
                          f"(indices.npy has {indices.shape[0]})")
    if obs.shape[0] != acts.shape[0] + num_traj:
        raise FormatError(f"{path}:obs.npy: {obs.shape[0]} rows; {num_traj} trajectories of {acts.shape[0]} actions "
                          f"need {acts.shape[0] + num_traj} (one final observation each)")
    if rews is not None and rews.shape[0] != acts.shape[0]:
        raise FormatError(f"{path}:rews.npy: {rews.shape[0]} rewards for {acts.shape[0]} actions")
    episodes, begin = [], 0
    for i in range(num_traj):
        end = acts.shape[0]
        if i + 1 < num_traj:
            v = float(indices.reshape(-1)[i])
            if not _integral(indices) or v < begin or v > acts.shape[0]:
                raise FormatError(f"{path}:indices.npy[{i}]: {_fmt_double(v)} is not a split point in "
                                  f"[{begin}, {acts.shape[0]}]")
            end = int(v)
        episodes.append(_Raw(f"{path}:trajectory {i}", obs[begin + i:end + i + 1], acts[begin:end],
                             None if rews is None else rews[begin:end], bool(terminal.reshape(-1)[i] != 0),
                             path + ":obs.npy", path + ":acts.npy", path + ":rews.npy", begin + i, begin, begin))
        begin = end
    return _build_dataset(episodes, _Space(), _Space(), options, path)


# ---------------------------------------------------------------------------
# JSON Lines (jsonl_dataset.cc).

_JSONL_FORMAT = "crirl.trajectories.v1"


def _dump(v) -> str:
    return json.dumps(v, separators=(",", ":"), ensure_ascii=False)


def _where(path, line, key) -> str:
    return f"{path}:{line}: {key}"


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _number(v, where) -> float:
    if _is_int(v) or isinstance(v, float):
        return float(v)
    raise FormatError(f"{where}: {_dump(v)} is not a number")


class _Column:
    """A NumericArray being filled one step at a time."""

    def __init__(self):
        self.rows: List[List[float]] = []
        self.rank = 0
        self.integral = True

    def append(self, v, where):
        if isinstance(v, list):
            if not v:
                raise FormatError(f"{where}: empty array")
            row = [_number(x, where) for x in v]
            integral = all(_is_int(x) for x in v)
            rank = 2
        else:
            row = [_number(v, where)]
            integral = _is_int(v)
            rank = 1
        if not self.rows:
            self.rank = rank
        elif self.rank != rank or (rank == 2 and len(self.rows[0]) != len(row)):
            prev = "a number" if self.rank == 1 else f"{len(self.rows[0])} values"
            raise FormatError(f"{where}: {_dump(v)} has another shape than the previous steps ({prev})")
        self.integral = self.integral and integral
        self.rows.append(row)

    def array(self) -> np.ndarray:
        """The values (as doubles, like the C++ NumericArray), typed int64
        when every value was a JSON integer; rank 1 for scalar steps."""
        if not self.rows:
            return np.zeros(0)
        a = np.array(self.rows, dtype=np.float64)
        if self.integral and np.all(np.abs(a) < 2.0**63):
            a = a.astype(np.int64)  # (huge integers stay doubles: the id check reports them)
        return a[:, 0] if self.rank == 1 else a


def _reject_constant(name):
    """NaN, Infinity: not JSON (the C++ reader's parser refuses them too)."""
    raise ValueError(name)


def _flag(v, where) -> bool:
    if isinstance(v, bool):
        return v
    if _is_int(v) and v in (0, 1):
        return v == 1
    raise FormatError(f"{where}: {_dump(v)} is not a boolean (true/false or 0/1)")


def _integer(v, where) -> int:
    if _is_int(v):
        return v
    raise FormatError(f"{where}: {_dump(v)} is not an integer")


def _check_keys(j, allowed, path, line):
    for key in j:
        if key not in allowed and key not in ("info", "infos"):
            raise FormatError(f"{_where(path, line, key)}: unknown key (expected {', '.join(sorted(allowed))}; "
                              f"rename with --column FIELD={key} or drop with --column -={key})")


def _read_jsonl(path, fmt, options: _Options) -> Dataset:
    to_field = {name: fld for fld, name in options.columns.items()}
    obs_space, act_space = _Space(), _Space()
    file_gamma = 0.0
    episodes: List[_Raw] = []
    columns: List[tuple] = []  # per episode: (observations, actions, rewards or None)
    mode = None
    current = None
    seen = set()
    expected_t = 0
    last_done = False
    any_content = False
    with open(path, "rb") as f:
        raw_lines = f.read().split(b"\n")
    if raw_lines and raw_lines[-1] == b"":
        raw_lines.pop()
    for line, raw in enumerate(raw_lines, 1):
        text = raw.decode("utf-8", errors="replace")
        if text.endswith("\r"):
            text = text[:-1]
        if line == 1 and text.startswith("\ufeff"):
            text = text[1:]
        if not text.strip(" \t"):
            continue
        try:
            obj = json.loads(text, parse_constant=_reject_constant)
        except (json.JSONDecodeError, ValueError):
            obj = None
        if not isinstance(obj, dict):
            raise FormatError(f"{path}:{line}: not a JSON object"
                              + ("" if any_content else " (is this a JSON Lines file? pass --format)"))
        j = {}
        for k, v in obj.items():
            fld = to_field.get(k)
            if fld is None:
                j[k] = v
            elif fld != "-":
                j[fld] = v
        first = not any_content
        any_content = True
        if first and "format" in j:
            if j["format"] != _JSONL_FORMAT:
                raise FormatError(f'{_where(path, line, "format")}: {_dump(j["format"])}, expected "{_JSONL_FORMAT}"')
            _check_keys(j, {"format", "num_states", "num_actions", "gamma"}, path, line)
            for key, space in (("num_states", obs_space), ("num_actions", act_space)):
                if key in j:
                    n = _integer(j[key], _where(path, line, key))
                    if n <= 0 or n > 2**31 - 1:
                        raise FormatError(f"{_where(path, line, key)}: must be positive")
                    space.discrete_n = n
            if "gamma" in j:
                file_gamma = _number(j["gamma"], _where(path, line, "gamma"))
            continue
        episode_line = "states" in j or "actions" in j
        line_mode = "episodes" if episode_line else "steps"
        if mode is not None and mode != line_mode:
            raise FormatError(f"{path}:{line}: an {'episode' if episode_line else 'step'} line in a file of "
                              f"{'step' if episode_line else 'episode'} lines")
        mode = line_mode
        label = f"{path}:{line}"
        if episode_line:
            _check_keys(j, {"states", "actions", "rewards", "terminated"}, path, line)
            cols = []
            for key in ("states", "actions"):
                if not isinstance(j.get(key), list) or not j[key]:
                    raise FormatError(f"{_where(path, line, key)}: missing or not a non-empty array")
                c = _Column()
                for i, v in enumerate(j[key]):
                    c.append(v, f"{_where(path, line, key)}[{i}]")
                cols.append(c.array())
            rewards = None
            if "rewards" in j:
                if not isinstance(j["rewards"], list):
                    raise FormatError(f"{_where(path, line, 'rewards')}: not an array")
                c = _Column()
                for i, v in enumerate(j["rewards"]):
                    where = f"{_where(path, line, 'rewards')}[{i}]"
                    if isinstance(v, list):
                        raise FormatError(f"{where}: not a number")
                    c.append(v, where)
                rewards = c.array() if c.rows else np.zeros(0)
            terminated = _flag(j["terminated"], _where(path, line, "terminated")) if "terminated" in j else False
            episodes.append(_Raw(label, cols[0], cols[1], rewards, terminated, f"{label}: states",
                                 f"{label}: actions", f"{label}: rewards"))
            continue
        _check_keys(j, {"episode", "t", "state", "action", "reward", "done"}, path, line)
        for key in ("episode", "t", "state", "action"):
            if key not in j:
                raise FormatError(f"{_where(path, line, key)}: missing")
        eid = _integer(j["episode"], _where(path, line, "episode"))
        t = _integer(j["t"], _where(path, line, "t"))
        if current is None or current != eid:
            if eid in seen:
                raise FormatError(f"{_where(path, line, 'episode')}: episode {eid} reappears after another episode "
                                  "(lines of an episode must be contiguous)")
            seen.add(eid)
            current = eid
            expected_t = 0
            episodes.append(_Raw(label, None, None, None, False, f"{label}: states", f"{label}: actions",
                                 f"{label}: rewards"))
            columns.append((_Column(), _Column(), None))
        elif last_done:
            raise FormatError(f"{_where(path, line - 1, 'done')}: set before the last step of episode {eid}")
        if t != expected_t:
            raise FormatError(f"{_where(path, line, 't')}: {t}, expected {expected_t}")
        expected_t += 1
        o, a, r = columns[-1]
        o.append(j["state"], _where(path, line, "state"))
        a.append(j["action"], _where(path, line, "action"))
        e = episodes[-1]
        e.observations_label = f"{path}: episode {eid}: state at t"
        e.actions_label = f"{path}: episode {eid}: action at t"
        e.rewards_label = f"{path}: episode {eid}: reward at t"
        if j.get("reward") is not None:
            if t == 0:
                r = _Column()
                columns[-1] = (o, a, r)
            if r is None:
                raise FormatError(f"{_where(path, line, 'reward')}: present here but not on the episode's "
                                  "earlier steps")
            r.rows.append([_number(j["reward"], _where(path, line, "reward"))])
            r.rank, r.integral = 1, False
        elif r is not None:
            raise FormatError(f"{_where(path, line, 'reward')}: missing, the episode's earlier steps have one")
        last_done = False
        if "done" in j:
            last_done = _flag(j["done"], _where(path, line, "done"))
            e.terminated = last_done
    step_episodes = [e for e in episodes if e.observations is None]
    for e, (o, a, r) in zip(step_episodes, columns):
        e.observations, e.actions = o.array(), a.array()
        e.rewards = r.array() if r is not None else None
    if not episodes:
        raise FormatError(f"{path}: no steps or episodes")
    return _build_dataset(episodes, obs_space, act_space, options, path, file_gamma)
# ---------------------------------------------------------------------------
# The CSV lexer of core/formats/csv_lexer.h: lines trimmed, blank and '#'
# lines skipped, a UTF-8 BOM dropped, fields split at ',' and trimmed, and
# messages "<source>:<line>:<column> (<name>): <what>".

def _csv_lines(path: str):
    """(line number, trimmed text) of the content lines of a CSV file."""
    with open(path, "rb") as f:
        raw = f.read()
    text = raw.decode("utf-8", errors="replace")
    if text.startswith("\ufeff"):
        text = text[1:]
    for number, line in enumerate(text.split("\n"), 1):
        line = line.strip(" \t\r\f\v")
        if line and not line.startswith("#"):
            yield number, line


def _split(line: str) -> List[str]:
    return [f.strip(" \t\r\f\v") for f in line.split(",")]


def _quote(text: str) -> str:
    shown = text[:40]
    escaped = shown.encode("unicode_escape").decode("ascii").replace('"', '\\"')
    return f'"{escaped}..."' if len(text) > 40 else f'"{escaped}"'


def _field_error(source, line, column, name, what) -> FormatError:
    """FieldError of csv_lexer.h; `column` is 0-based."""
    if name:
        return FormatError(f"{source}:{line}:{column + 1} ({name}): {what}")
    return FormatError(f"{source}:{line}:{column + 1}: {what}")


_INT_RE = None


def _parse_int32(text: str) -> int:
    """int, or ValueError(reason) as csv_lexer.h ParseInt32."""
    import re
    global _INT_RE
    if _INT_RE is None:
        _INT_RE = re.compile(r"[+-]?[0-9]+\Z")
    digits = text[1:] if len(text) > 1 and text[0] == "+" and text[1] != "-" else text
    if not _INT_RE.match(digits) or digits.startswith("+"):
        raise ValueError(f"{_quote(text)} is not an integer")
    v = int(digits)
    if not -2**63 <= v < 2**63:
        raise ValueError(f"{_quote(text)} is out of range for an integer")
    if not -2**31 <= v < 2**31:
        raise ValueError(f"{_quote(text)} is out of range for a 32-bit integer")
    return v


def _parse_finite(text: str) -> float:
    """float, or ValueError(reason) as csv_lexer.h ParseFiniteDouble."""
    import re
    digits = text[1:] if len(text) > 1 and text[0] == "+" and text[1] != "-" else text
    if not re.match(r"-?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?\Z", digits):
        if re.match(r"-?(inf|infinity|nan)\Z", digits, re.IGNORECASE):
            raise ValueError(f"{_quote(text)} is not a finite number")
        raise ValueError(f"{_quote(text)} is not a number")
    v = float(digits)
    if not np.isfinite(v):
        raise ValueError(f"{_quote(text)} is out of the range of a double")
    return v


def _looks_numeric(text: str) -> bool:
    return bool(text) and (text[0].isdigit() or text[0] in "-+.")


def read_features(path: str, num_states: int = 0) -> np.ndarray:
    """The state features CSV (`state,f0,f1,...`, one row per state id
    0..S-1 in any order; docs/file-formats.md) as an S x F float64 array.
    S is num_states when > 0, else max id + 1. FormatError with the C++
    reader's message (core/formats/csv.h ReadStateFeatures) otherwise."""
    if not os.path.exists(path):
        raise FileNotFoundError(f"cannot open {path}: No such file or directory")
    lines = _csv_lines(path)
    first = next(lines, None)
    if first is None:
        raise FormatError(f"{path}: no data rows (the file is empty)")
    header_line, header_text = first
    header = _split(header_text)
    if header[0] != "state":
        raise _field_error(path, header_line, 0, header[0],
                           f'the first column of the header must be "state", got {_quote(header[0])}'
                           + (" (the first row must be the header)" if _looks_numeric(header[0]) else ""))
    if len(header) < 2:
        raise _field_error(path, header_line, 1, "", 'the header has no feature columns after "state"')
    for i, name in enumerate(header[1:], 1):
        if not name:
            raise _field_error(path, header_line, i, "", "empty column name in the header")
    rows: Dict[int, List[float]] = {}
    line_of: Dict[int, int] = {}
    for line, text in lines:
        fields = _split(text)
        if len(fields) < len(header):
            raise _field_error(path, line, len(fields), header[len(fields)],
                               f"missing field: the row has {len(fields)} fields but the header has {len(header)}")
        if len(fields) > len(header):
            raise _field_error(path, line, len(header), "",
                               f"extra field: the row has {len(fields)} fields but the header has {len(header)}")
        try:
            s = _parse_int32(fields[0])
        except ValueError as e:
            raise _field_error(path, line, 0, "state", str(e)) from None
        if s < 0:
            raise _field_error(path, line, 0, "state", f"{s} is negative")
        if num_states > 0 and s >= num_states:
            raise _field_error(path, line, 0, "state",
                               f"{s} is out of range [0, {num_states}) (num_states = {num_states})")
        if s in line_of:
            raise _field_error(path, line, 0, "state", f"duplicate state {s} (first on line {line_of[s]})")
        values = []
        for f in range(1, len(header)):
            try:
                values.append(_parse_finite(fields[f]))
            except ValueError as e:
                raise _field_error(path, line, f, header[f], str(e)) from None
        rows[s], line_of[s] = values, line
    if not rows:
        raise FormatError(f"{path}: no data rows (only a header)")
    n = num_states if num_states > 0 else max(rows) + 1
    if len(rows) != n:
        missing = next(i for i in range(n) if i not in rows)
        why = f"num_states = {num_states}" if num_states > 0 else f"inferred from the largest state id, {max(rows)}"
        raise FormatError(f"{path}: state {missing} has no row; every state 0..{n - 1} needs exactly one ({why})")
    out = np.empty((n, len(header) - 1))
    for s, values in rows.items():
        out[s] = values
    return out
