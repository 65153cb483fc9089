"""JSON Lines trajectories, one step or one episode per line
(core/formats/jsonl_dataset.cc)."""
from __future__ import annotations

import json
from typing import List

import numpy as np

from crirl.formats.dataset import Dataset, FormatError, _Options
from crirl.formats.episode_arrays import _build_dataset, _Raw, _Space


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
