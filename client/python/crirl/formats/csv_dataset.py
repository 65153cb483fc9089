"""crirl's CSV and TSV trajectories, finite and continuous, with foreign
column names mapped (core/formats/dataset_reader.cc NormaliseCsv, csv.cc,
csv_episodes.h, continuous_csv.cc)."""
from __future__ import annotations

from typing import Dict, List, Optional

import numpy as np

from crirl.formats.csv_lexer import (_field_error, _header, _looks_numeric, _parse_finite, _parse_int32,
                                     _parse_int64, _quote, _split)
from crirl.formats.dataset import Dataset, FormatError, _check_gamma, _Options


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


def _gamma_after_rows(path, episodes, options: _Options) -> float:
    """The dataset's discount once its rows are read (FormatError when only
    the header was there, or for a gamma outside (0, 1])."""
    if not episodes:
        raise FormatError(f"{path}: no data rows (only a header)")
    gamma = options.gamma or 0.99
    _check_gamma(path, gamma)
    return gamma


_FINITE_COLUMNS = ("episode", "t", "state", "action", "reward", "done")


def _read_csv(path, fmt, options: _Options) -> Dataset:
    lines = _normalise_csv(path, fmt == "tsv", options)
    content = _content_lines(lines)
    header_line, names = _header(path, content)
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
    gamma = _gamma_after_rows(path, states, options)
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
    gamma = _gamma_after_rows(path, episodes, options)
    ds, da = len(cols["state"]), len(cols["action"])
    arrays = [np.array(e, dtype=np.float64) for e in episodes]
    return Dataset(states=[x[:, :ds] for x in arrays], actions=[x[:, ds:ds + da] for x in arrays],
                   rewards=[x[:, ds + da] for x in arrays] if rc >= 0 else None, terminated=terminated,
                   gamma=gamma)
