"""Demonstrations as numpy arrays, read from the formats crirl's CLI reads
(docs/file-formats.md): crirl CSV / TSV (with column renames), Minari and
D4RL HDF5 (h5py, optional), imitation's npz and JSONL. The layouts and rules
are those of core/formats/*.h; the C++ readers are the reference and the
tests compare the two.
"""
from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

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
        return np.asarray(self.states[0]).ndim == 1

    @property
    def num_steps(self) -> int:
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


def _format_of(path: str, fmt: Optional[str]) -> str:
    if fmt and fmt != "auto":
        return {"h5": "hdf5", "minari": "hdf5", "d4rl": "hdf5", "ndjson": "jsonl", "imitation": "npz"}.get(fmt, fmt)
    ext = os.path.splitext(path)[1].lower()
    table = {".csv": "csv", ".txt": "csv", ".tsv": "tsv", ".h5": "hdf5", ".hdf5": "hdf5", ".hdf": "hdf5",
             ".npz": "npz", ".jsonl": "jsonl", ".ndjson": "jsonl", ".json": "jsonl"}
    if ext not in table:
        raise FormatError(f"{path}: cannot tell the format from the extension {ext!r}; pass format=")
    return table[ext]


def read(path: str, format: Optional[str] = None, columns: Optional[Dict[str, str]] = None,
         num_states: int = 0, num_actions: int = 0, gamma: Optional[float] = None) -> Dataset:
    """Reads a dataset. columns maps crirl fields to the file's names
    ({"state": "observation"}; "-" as a value's key drops a column:
    {"-": "truncated"}) for CSV, TSV and JSONL."""
    fmt = _format_of(path, format)
    if not os.path.exists(path):
        raise FileNotFoundError(path)
    reader = {"csv": _read_csv, "tsv": _read_csv, "hdf5": _read_hdf5, "npz": _read_npz, "jsonl": _read_jsonl}
    if fmt not in reader:
        raise FormatError(f"format {fmt!r} is not one of csv, tsv, hdf5, npz, jsonl")
    d = reader[fmt](path, fmt, columns or {})
    if num_states:
        if d.num_states and d.num_states != num_states:
            raise FormatError(f"{path}: the file declares {d.num_states} states, num_states says {num_states}")
        d.num_states = num_states
    if num_actions:
        if d.num_actions and d.num_actions != num_actions:
            raise FormatError(f"{path}: the file declares {d.num_actions} actions, num_actions says {num_actions}")
        d.num_actions = num_actions
    if gamma:
        d.gamma = gamma
    return d


def _group(path, rows, key_episode, key_t, done_of):
    """Rows (dicts) -> list of (rows of one episode); the CSV rules."""
    episodes, seen, current = [], set(), None
    for line, row in rows:
        e = int(row[key_episode])
        if e != current:
            if e in seen:
                raise FormatError(f"{path}:{line}: episode {e} reappears after another episode")
            seen.add(e)
            current = e
            episodes.append([])
        t = int(row[key_t])
        if t != len(episodes[-1]):
            raise FormatError(f"{path}:{line}: t = {t}, expected {len(episodes[-1])}")
        episodes[-1].append((line, row))
    return episodes


def _read_csv(path, fmt, columns):
    rename = {v: k for k, v in columns.items()}
    with open(path, newline="", encoding="utf-8-sig") as f:
        lines = [(i + 1, l) for i, l in enumerate(f.read().splitlines()) if l.strip() and not l.lstrip().startswith("#")]
    if not lines:
        raise FormatError(f"{path}: no data rows")
    delim = "\t" if fmt == "tsv" else ","
    header = [h.strip() for h in next(csv.reader([lines[0][1]], delimiter=delim))]
    names = []
    for i, h in enumerate(header):
        n = rename.get(h, h)
        for fld, prefix in columns.items():
            if fld in ("state", "action") and h.startswith(prefix + "_") and h[len(prefix) + 1:].isdigit():
                n = fld + h[len(prefix):]
        names.append("-" if (i == 0 and h == "") else n)
    rows = []
    for line, text in lines[1:]:
        values = [v.strip() for v in next(csv.reader([text], delimiter=delim))]
        if len(values) != len(names):
            raise FormatError(f"{path}:{line}: {len(values)} fields, the header has {len(names)}")
        rows.append((line, {n: v for n, v in zip(names, values) if n != "-"}))
    known = {"episode", "t", "state", "action", "reward", "done"}
    state_cols = sorted((n for n in names if n.startswith("state_")), key=lambda n: int(n[6:]))
    action_cols = sorted((n for n in names if n.startswith("action_")), key=lambda n: int(n[7:]))
    for n in names:
        if n != "-" and n not in known and n not in state_cols and n not in action_cols:
            raise FormatError(f"{path}:{lines[0][0]}: unknown column {n!r} (map it with columns=)")
    episodes = _group(path, rows, "episode", "t", None)
    continuous = bool(state_cols)
    has_reward = "reward" in names
    out = Dataset(states=[], actions=[], rewards=[] if has_reward else None, terminated=[])
    for ep in episodes:
        if continuous:
            out.states.append(np.array([[float(r[c]) for c in state_cols] for _, r in ep]))
            out.actions.append(np.array([[float(r[c]) for c in action_cols] for _, r in ep]))
        else:
            out.states.append(np.array([int(r["state"]) for _, r in ep], dtype=np.int64))
            out.actions.append(np.array([int(r["action"]) for _, r in ep], dtype=np.int64))
        if has_reward:
            out.rewards.append(np.array([float(r["reward"]) for _, r in ep]))
        out.terminated.append("done" in names and ep[-1][1]["done"] == "1")
    return out


def _space(attrs, key, size_key):
    if key in attrs:
        text = attrs[key]
        text = text.decode() if isinstance(text, bytes) else str(text)
        sp = json.loads(text)
        if sp.get("type") == "Discrete":
            return int(sp["n"]), int(sp.get("start", 0))
        if sp.get("type") != "Box":
            raise FormatError(f"@{key}: a {sp.get('type')} space; crirl reads Discrete or Box spaces")
        return 0, 0
    return (int(attrs[size_key]), 0) if size_key in attrs else (0, 0)


def _arrays_to_dataset(path, obs, acts, rews, terminated, num_states=0, num_actions=0, start=(0, 0), gamma=0.99):
    finite = all(np.issubdtype(o.dtype, np.integer) and o.ndim == 1 for o in obs)
    if finite:
        states = [o.astype(np.int64) - start[0] for o in obs]
        actions = [a.astype(np.int64) - start[1] for a in acts]
    else:
        states = [np.asarray(o, np.float64).reshape(len(o), -1) for o in obs]
        actions = [np.asarray(a, np.float64).reshape(len(a), -1) for a in acts]
    return Dataset(states=states, actions=actions,
                   rewards=None if rews is None else [np.asarray(r, np.float64) for r in rews],
                   terminated=[bool(t) for t in terminated], num_states=num_states, num_actions=num_actions,
                   gamma=gamma)


def _read_hdf5(path, fmt, columns):
    import h5py  # python3-h5py
    with h5py.File(path, "r") as h:
        ns, s0 = _space(h.attrs, "observation_space", "num_states")
        na, a0 = _space(h.attrs, "action_space", "num_actions")
        gamma = float(h.attrs.get("gamma", 0.99))
        groups = sorted((k for k in h.keys() if k.startswith("episode_") and k[8:].isdigit()), key=lambda k: int(k[8:]))
        obs, acts, rews, term = [], [], [], []
        if groups:
            for g in groups:
                e = h[g]
                if isinstance(e["observations"], h5py.Group):
                    raise FormatError(f"{path}:{g}/observations: a group with keys {sorted(e['observations'].keys())}")
                a = e["actions"][()]
                o = e["observations"][()][: len(a)]
                obs.append(o)
                acts.append(a)
                rews.append(e["rewards"][()] if "rewards" in e else None)
                term.append(bool(e["terminations"][-1]) if "terminations" in e else False)
        elif "observations" in h:
            o_all, a_all = h["observations"][()], h["actions"][()]
            r_all = h["rewards"][()] if "rewards" in h else None
            terminals = h["terminals"][()] if "terminals" in h else np.zeros(len(a_all), bool)
            timeouts = h["timeouts"][()] if "timeouts" in h else np.zeros(len(a_all), bool)
            ends = list(np.flatnonzero(terminals | timeouts) + 1)
            if not ends or ends[-1] != len(a_all):
                ends.append(len(a_all))
            begin = 0
            for end in ends:
                obs.append(o_all[begin:end])
                acts.append(a_all[begin:end])
                rews.append(None if r_all is None else r_all[begin:end])
                term.append(bool(terminals[end - 1]))
                begin = end
        else:
            raise FormatError(f"{path}: neither Minari (episode_N groups) nor D4RL (observations, ...) layout")
    rewards = rews if all(r is not None for r in rews) else None
    return _arrays_to_dataset(path, obs, acts, rewards, term, ns, na, (s0, a0), gamma)


def _read_npz(path, fmt, columns):
    z = np.load(path, allow_pickle=False)
    for k in ("obs", "acts", "terminal", "indices"):
        if k not in z.files:
            raise FormatError(f"{path}: missing {k}.npy (imitation's layout)")
    idx = z["indices"].astype(np.int64)
    acts = np.split(z["acts"], idx)
    obs = [o[:-1] for o in np.split(z["obs"], idx + np.arange(len(idx)) + 1)]
    rews = np.split(z["rews"], idx) if "rews" in z.files else None
    return _arrays_to_dataset(path, obs, acts, rews, z["terminal"])


def _read_jsonl(path, fmt, columns):
    rename = {v: k for k, v in columns.items()}
    header, steps, episodes = {}, [], []
    with open(path, encoding="utf-8-sig") as f:
        for line, text in enumerate(f, 1):
            if not text.strip():
                continue
            try:
                raw = json.loads(text)
            except json.JSONDecodeError as e:
                raise FormatError(f"{path}:{line}: not a JSON object ({e})") from None
            j = {rename.get(k, k): v for k, v in raw.items() if rename.get(k, k) != "-"}
            if "format" in j:
                header = j
            elif "states" in j or "actions" in j:
                episodes.append(j)
            else:
                steps.append((line, j))
    if steps:
        grouped = _group(path, steps, "episode", "t", None)
        episodes = [{"states": [r["state"] for _, r in ep], "actions": [r["action"] for _, r in ep],
                     **({"rewards": [r["reward"] for _, r in ep]} if "reward" in ep[0][1] else {}),
                     "terminated": bool(ep[-1][1].get("done", False))} for ep in grouped]
    if not episodes:
        raise FormatError(f"{path}: no steps or episodes")
    obs = [np.array(e["states"]) for e in episodes]
    acts = [np.array(e["actions"]) for e in episodes]
    rews = [np.array(e["rewards"], np.float64) for e in episodes] if all("rewards" in e for e in episodes) else None
    return _arrays_to_dataset(path, obs, acts, rews, [e.get("terminated", False) for e in episodes],
                              int(header.get("num_states", 0)), int(header.get("num_actions", 0)),
                              gamma=float(header.get("gamma", 0.99)))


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
