"""The Dataset the readers return and the FormatError they raise."""
from __future__ import annotations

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


@dataclass
class _Options:
    num_states: int
    num_actions: int
    gamma: float
    kind: str
    columns: Dict[str, str]
    observation_key: str = ""
    absorbing_state: int = -1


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
