"""The format-neutral middle of the array readers (HDF5, npz, JSONL):
episodes as arrays typed as the file typed them, and the one function that
turns them into a Dataset with the rules and messages of
core/formats/episode_arrays.cc BuildDataset."""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from crirl.formats.dataset import Dataset, FormatError, _check_gamma, _fmt_double, _Options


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


def _resolve_size(given: int, space: _Space, source: str, flag: str, absorbing_state: int = -1) -> int:
    if given > 0 and space.discrete_n is not None and space.discrete_n != given:
        n = space.discrete_n
        if given == n + 1 and absorbing_state == n:
            return given  # the extra state is the absorbing one (Taxi-v3's 500 -> crirl's 501)
        hint = f" (with --absorbing-state {n} the extra state is the absorbing one)" if given == n + 1 else ""
        raise FormatError(f"{source}: the file declares {n} {flag[6:]}, {flag} says {given}{hint}")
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
    gamma = options.gamma if options.gamma != 0 else (file_gamma if file_gamma > 0 else 0.99)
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
        ns = _resolve_size(options.num_states, obs_space, source, "--num-states", options.absorbing_state)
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
