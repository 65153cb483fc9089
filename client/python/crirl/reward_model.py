"""A recovered reward evaluated locally, without a server: the finite reward
table or the continuous kNN reward model of core/knn_reward.h, loaded from
the files the CLI writes (`crirl solve --out` / `--model`, `crirl result
--out`) or built from a Client.result(). numpy batches in, numpy out:

    model = crirl.RewardModel.load("model.json")
    r = model(states, actions)          # (n, d), (n, m) -> (n,)

The continuous model evaluates the formula of docs/algorithm.md ("The
continuous reward model, written out"), the one `crirl reward eval --model`
evaluates, with scipy's cKDTree for the neighbour search (python3-scipy):
the same values to round-off (tests/python/test_reward_model.py compares
the two on the CLI's own files).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any, Dict, Optional

import numpy as np

from crirl.formats import FormatError

REWARD_MODEL_FORMAT = "crirl.knn_reward_model.v1"
CONTINUOUS_RESULT_FORMAT = "crirl.continuous_result.v1"
FINITE_RESULT_FORMAT = "crirl.finite_result.v1"


@dataclass(frozen=True)
class KnnOptions:
    """The kNN extension's settings (core/knn_reward.h KnnRewardOptions;
    defaults are the thesis's)."""

    num_neighbors: int = 2          # k
    state_bandwidth: float = 4.0    # sigma_S
    action_bandwidth: float = 4.0   # sigma_A
    penalize: bool = False          # soft penalisation of thesis 5.3.3
    alpha: float = 0.5              # weight of the scaled reward
    penalty_bandwidth: float = 4.0  # sigma_p
    penalty_neighbors: int = 5      # k_p

    def validate(self):
        """ValueError naming the field, as KnnRewardOptions::Validate."""
        if self.num_neighbors < 1:
            raise ValueError(f"num_neighbors: {self.num_neighbors} must be >= 1")
        for name in ("state_bandwidth", "action_bandwidth", "penalty_bandwidth"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{name}: {v} must be finite and > 0")
        if not (0.0 <= self.alpha <= 1.0):
            raise ValueError(f"alpha: {self.alpha} is outside [0, 1]")
        if self.penalty_neighbors < 1:
            raise ValueError(f"penalty_neighbors: {self.penalty_neighbors} must be >= 1")


class RewardModel:
    """A reward R(s, a) evaluated locally. Call it on batches:
    model(states, actions) -> float64 array (n,). Finite models take integer
    state and action ids; continuous models take (n, state_dim) and
    (n, action_dim) real arrays (1-D arrays are columns when the dimension
    is 1). Build one with RewardModel.load(path) or Result.reward_model()."""

    kind: str = ""  # "finite" or "continuous"

    @staticmethod
    def load(path: str) -> "RewardModel":
        """Reads a crirl result JSON (crirl.finite_result.v1 with a
        reward_table, or crirl.continuous_result.v1) or a reward model JSON
        (crirl.knn_reward_model.v1). FormatError ("path: json.path: what")
        for a document that is not one of these or is malformed;
        FileNotFoundError if the file does not exist."""
        if os.path.isdir(path):
            raise IsADirectoryError(f"cannot open {path}: it is a directory")
        with open(path, "rb") as f:
            text = f.read()
        try:
            document = json.loads(text)
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise FormatError(f"{path}: not valid JSON: {e}") from None
        return RewardModel.from_json(document, source=path)

    @staticmethod
    def from_json(document: Any, source: str = "<json>") -> "RewardModel":
        """The model of a parsed result or reward model document (see
        load); `source` starts every error message."""
        fmt = document.get("format") if isinstance(document, dict) else None
        try:
            if fmt == CONTINUOUS_RESULT_FORMAT:
                if "model" not in document:
                    raise FormatError("model: missing")
                return KnnRewardModel._from_json(document["model"], "model")
            if fmt == REWARD_MODEL_FORMAT:
                return KnnRewardModel._from_json(document, "model")
            if fmt == FINITE_RESULT_FORMAT:
                return TableRewardModel._from_result_json(document)
            raise FormatError(
                f'format: expected "{REWARD_MODEL_FORMAT}" (a reward model), "{CONTINUOUS_RESULT_FORMAT}" '
                f'(a continuous result) or "{FINITE_RESULT_FORMAT}" (a finite result), got '
                f'{"no format" if fmt is None else json.dumps(fmt)}')
        except FormatError as e:
            raise FormatError(f"{source}: {e}") from None

    def __call__(self, states, actions) -> np.ndarray:
        raise NotImplementedError


class TableRewardModel(RewardModel):
    """A finite reward table R[s, a] (num_states x num_actions), unvisited
    pairs holding the completion penalty (docs/algorithm.md, completion)."""

    kind = "finite"

    def __init__(self, table):
        table = np.array(table, dtype=np.float64)
        if table.ndim != 2 or table.size == 0:
            raise ValueError(f"table: shape {table.shape}, expected (num_states, num_actions)")
        self.table = table
        self.table.setflags(write=False)

    @property
    def num_states(self) -> int:
        """|S|, the table's rows."""
        return self.table.shape[0]

    @property
    def num_actions(self) -> int:
        """|A|, the table's columns."""
        return self.table.shape[1]

    @classmethod
    def _from_result_json(cls, document) -> "TableRewardModel":
        table = document.get("reward_table")
        if table is None:
            raise FormatError("reward_table: missing (solve with --num-states and --num-actions, or "
                              "download the job's result, to get the full table)")
        if not isinstance(table, list) or not table or not all(isinstance(r, list) for r in table):
            raise FormatError("reward_table: expected an array of arrays")
        width = len(table[0])
        for s, row in enumerate(table):
            if len(row) != width:
                raise FormatError(f"reward_table[{s}]: {len(row)} values, expected {width}")
            for a, v in enumerate(row):
                if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                    raise FormatError(f"reward_table[{s}][{a}]: expected a finite number, got {json.dumps(v)}")
        return cls(table)

    def __call__(self, states, actions) -> np.ndarray:
        """R[s_i, a_i] for integer arrays of ids (any matching shapes);
        ValueError naming "states" or "actions" for an id out of range."""
        s = np.asarray(states)
        a = np.asarray(actions)
        for name, x, n in (("states", s, self.num_states), ("actions", a, self.num_actions)):
            if x.size and not np.issubdtype(x.dtype, np.integer):
                if not np.all(np.isfinite(x)) or not np.all(x == np.round(x)):
                    raise ValueError(f"{name}: expected integer ids")
            if x.size and (x.min() < 0 or x.max() >= n):
                bad = int(x.ravel()[np.flatnonzero((x.ravel() < 0) | (x.ravel() >= n))[0]])
                raise ValueError(f"{name}: id {bad} is outside [0, {n})")
        if s.shape != a.shape:
            raise ValueError(f"actions: shape {a.shape}, expected {s.shape} (one per state)")
        return self.table[s.astype(np.int64), a.astype(np.int64)]

    def __repr__(self):
        return f"TableRewardModel({self.num_states} states x {self.num_actions} actions)"


def _finite(value, path) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FormatError(f"{path}: expected a number, got {_describe(value)}")
    if not math.isfinite(value):
        raise FormatError(f"{path}: must be finite")
    return float(value)


def _describe(value) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, float):
        return "a non-integer number"
    if isinstance(value, int):
        return "an integer"
    return {dict: "object", list: "array", str: "string", type(None): "null"}.get(type(value), "value")


def _int_at_least(value, path, lowest) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise FormatError(f"{path}: expected an integer, got {_describe(value)}")
    if value > 2**31 - 1:
        raise FormatError(f"{path}: is out of range for a 32-bit integer")
    if value < lowest:
        raise FormatError(f"{path}: must be >= {lowest}, got {value}")
    return value


def _member(obj, path, key):
    if key not in obj:
        raise FormatError(f"{path}.{key}: missing")
    return obj[key]


def _object(value, path):
    if not isinstance(value, dict):
        raise FormatError(f"{path}: expected an object, got {_describe(value)}")
    return value


def _rows(value, path, rows, rows_name, cols, cols_name) -> np.ndarray:
    if not isinstance(value, list):
        raise FormatError(f"{path}: expected an array of arrays, got {_describe(value)}")
    if rows >= 0 and len(value) != rows:
        raise FormatError(f"{path}: {len(value)} rows, expected {rows} ({rows_name})")
    if not value:
        raise FormatError(f"{path}: has no rows; a model needs at least one support pair")
    try:
        out = np.array(value, dtype=np.float64)
        ok = out.shape == (len(value), cols) and np.all(np.isfinite(out))
    except (TypeError, ValueError):
        ok = False
    if ok:
        return out
    for i, row in enumerate(value):  # find the first offender for the message
        if not isinstance(row, list):
            raise FormatError(f"{path}[{i}]: expected an array, got {_describe(row)}")
        if len(row) != cols:
            raise FormatError(f"{path}[{i}]: {len(row)} values, expected {cols_name} = {cols}")
        for j, v in enumerate(row):
            _finite(v, f"{path}[{i}][{j}]")
    raise FormatError(f"{path}: expected rows of finite numbers")


class KnnRewardModel(RewardModel):
    """The kNN-extended continuous reward of core/knn_reward.h (thesis
    4.3.3, soft penalisation of 5.3.3), formula in docs/algorithm.md:

        x = (s / sigma_S, a / sigma_A);  N_k(x) = the k support points nearest x
        Rhat(s, a) = sum_{i in N_k} w_i r_i / sum_{i in N_k} w_i,
                     w_i = exp(-(||x - x_i||^2 - min_j ||x - x_j||^2) / 2)
    and with the penalty
        R = alpha clip((Rhat - r_min) / (r_max - r_min), 0, 1)
            + (1 - alpha) min(1, P(s, a) / P_max),
        P(s, a) = sum over the k_p nearest in (s, a) / sigma_p of
                  exp(-||(s, a) - (s_i, a_i)||^2 / (2 sigma_p^2)),
        P_max = max over the support pairs of P.

    The support points are kept as given; the kd-trees are built once
    (O(n log n))."""

    kind = "continuous"

    def __init__(self, support_states, support_actions, values, options: Optional[KnnOptions] = None):
        options = options or KnnOptions()
        options.validate()
        s = np.array(support_states, dtype=np.float64)
        a = np.array(support_actions, dtype=np.float64)
        v = np.array(values, dtype=np.float64).ravel()
        if s.ndim == 1:
            s = s.reshape(-1, 1)
        if a.ndim == 1:
            a = a.reshape(-1, 1)
        n = s.shape[0]
        if n == 0 or s.ndim != 2 or s.shape[1] == 0:
            raise ValueError(f"support_states: shape {s.shape}, expected at least one row and column")
        if a.ndim != 2 or a.shape[0] != n or a.shape[1] == 0:
            raise ValueError(f"support_actions: shape {a.shape}, expected {n} rows (one per support state)")
        if v.size != n:
            raise ValueError(f"values: size {v.size}, expected {n} (one per support pair)")
        for name, x in (("support_states", s), ("support_actions", a), ("values", v)):
            if not np.all(np.isfinite(x)):
                raise ValueError(f"{name}: contains NaN or infinite values")
        self.support_states, self.support_actions, self.values = s, a, v
        for x in (s, a, v):
            x.setflags(write=False)
        self.options = options
        self.reward_min = float(v.min())
        self.reward_max = float(v.max())
        o = options
        self._k = min(o.num_neighbors, n)
        self._k_p = min(o.penalty_neighbors, n) if o.penalize else 0
        # As in core/knn_reward.cc: with sigma_S == sigma_A the penalty space is
        # the reward space scaled by sigma_S / sigma_p, so one tree serves both.
        self._shared = o.penalize and o.state_bandwidth == o.action_bandwidth
        self._k_query = max(self._k, self._k_p) if self._shared else self._k
        self._penalty_scale = (o.state_bandwidth / o.penalty_bandwidth) ** 2 if self._shared else 1.0
        self._points = self._scale(s, a, 1.0 / o.state_bandwidth, 1.0 / o.action_bandwidth)
        self._tree = _tree(self._points)
        self._penalty_tree = None
        self.penalty_normalizer = 0.0
        if o.penalize:
            if self._shared:
                d2 = self._search(self._tree, self._points, self._k_p)[0] * self._penalty_scale
            else:
                inv_p = 1.0 / o.penalty_bandwidth
                self._penalty_points = self._scale(s, a, inv_p, inv_p)
                self._penalty_tree = _tree(self._penalty_points)
                d2 = self._search(self._penalty_tree, self._penalty_points, self._k_p)[0]
            self.penalty_normalizer = float(np.exp(-0.5 * d2).sum(axis=1).max())

    @staticmethod
    def _scale(s, a, inv_s, inv_a) -> np.ndarray:
        return np.ascontiguousarray(np.hstack([s * inv_s, a * inv_a]))

    @staticmethod
    def _search(tree, points, k):
        """Squared distances (m x k, ascending) and indices of the k nearest."""
        dist, idx = tree.query(points, k=k, workers=1)
        if k == 1:
            dist, idx = dist[:, None], idx[:, None]
        return dist * dist, idx

    @property
    def state_dim(self) -> int:
        """d, the columns of the support states."""
        return self.support_states.shape[1]

    @property
    def action_dim(self) -> int:
        """m, the columns of the support actions."""
        return self.support_actions.shape[1]

    @property
    def num_support(self) -> int:
        """n, the number of support pairs."""
        return self.support_states.shape[0]

    @classmethod
    def _from_json(cls, doc, path) -> "KnnRewardModel":
        _object(doc, path)
        fmt = _member(doc, path, "format")
        if fmt != REWARD_MODEL_FORMAT:
            raise FormatError(f'{path}.format: expected "{REWARD_MODEL_FORMAT}", got {json.dumps(fmt)}')
        state_dim = _int_at_least(_member(doc, path, "state_dim"), f"{path}.state_dim", 1)
        action_dim = _int_at_least(_member(doc, path, "action_dim"), f"{path}.action_dim", 1)
        s = _rows(_member(doc, path, "support_states"), f"{path}.support_states", -1, "", state_dim, "state_dim")
        n = s.shape[0]
        rows_name = f"the rows of {path}.support_states"
        a = _rows(_member(doc, path, "support_actions"), f"{path}.support_actions", n, rows_name, action_dim,
                  "action_dim")
        values = _member(doc, path, "values")
        if not isinstance(values, list):
            raise FormatError(f"{path}.values: expected an array of numbers, got {_describe(values)}")
        if len(values) != n:
            raise FormatError(f"{path}.values: {len(values)} values, expected {n} ({rows_name})")
        v = np.array([_finite(x, f"{path}.values[{i}]") for i, x in enumerate(values)])
        kp = f"{path}.kernel"
        kernel = _object(_member(doc, path, "kernel"), kp)
        k = _int_at_least(_member(kernel, kp, "num_neighbors"), f"{kp}.num_neighbors", 1)
        sigma_s = _positive(_member(kernel, kp, "state_bandwidth"), f"{kp}.state_bandwidth")
        sigma_a = _positive(_member(kernel, kp, "action_bandwidth"), f"{kp}.action_bandwidth")
        pp = f"{path}.penalty"
        penalty = _object(_member(doc, path, "penalty"), pp)
        enabled = _member(penalty, pp, "enabled")
        if not isinstance(enabled, bool):
            raise FormatError(f"{pp}.enabled: expected true or false, got {_describe(enabled)}")
        alpha = _finite(_member(penalty, pp, "alpha"), f"{pp}.alpha")
        if not 0.0 <= alpha <= 1.0:
            raise FormatError(f"{pp}.alpha: must be in [0, 1], got {alpha:g}")
        sigma_p = _positive(_member(penalty, pp, "bandwidth"), f"{pp}.bandwidth")
        k_p = _int_at_least(_member(penalty, pp, "num_neighbors"), f"{pp}.num_neighbors", 1)
        return cls(s, a, v, KnnOptions(num_neighbors=k, state_bandwidth=sigma_s, action_bandwidth=sigma_a,
                                       penalize=enabled, alpha=alpha, penalty_bandwidth=sigma_p,
                                       penalty_neighbors=k_p))

    @classmethod
    def from_spec(cls, support_states, support_actions, values, knn: Dict) -> "KnnRewardModel":
        """A model from a job result's arrays and its KnnRewardSpec fields
        (neighbors, state_bandwidth, ..., 0 = the server's default)."""
        d = KnnOptions()
        return cls(support_states, support_actions, values, KnnOptions(
            num_neighbors=int(knn.get("neighbors") or d.num_neighbors),
            state_bandwidth=float(knn.get("state_bandwidth") or d.state_bandwidth),
            action_bandwidth=float(knn.get("action_bandwidth") or d.action_bandwidth),
            penalize=bool(knn.get("penalize", False)),
            alpha=float(knn.get("alpha") or d.alpha),
            penalty_bandwidth=float(knn.get("penalty_bandwidth") or d.penalty_bandwidth),
            penalty_neighbors=int(knn.get("penalty_neighbors") or d.penalty_neighbors)))

    def to_json(self) -> Dict:
        """The crirl.knn_reward_model.v1 document (docs/file-formats.md)."""
        o = self.options
        return {"format": REWARD_MODEL_FORMAT, "state_dim": self.state_dim, "action_dim": self.action_dim,
                "support_states": self.support_states.tolist(), "support_actions": self.support_actions.tolist(),
                "values": self.values.tolist(),
                "kernel": {"num_neighbors": o.num_neighbors, "state_bandwidth": o.state_bandwidth,
                           "action_bandwidth": o.action_bandwidth},
                "penalty": {"enabled": o.penalize, "alpha": o.alpha, "bandwidth": o.penalty_bandwidth,
                            "num_neighbors": o.penalty_neighbors}}

    def save(self, path: str):
        """Writes the model as crirl.knn_reward_model.v1 JSON (shortest
        round-trip numbers), the file `crirl reward eval --model`, `crirl
        eval --model` and `crirl plot surface --model` read."""
        with open(path, "w", encoding="utf-8") as f:
            json.dump(self.to_json(), f, indent=2)
            f.write("\n")

    def _query(self, x, dim, name) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 1:
            x = x.reshape(-1, 1) if dim == 1 else x.reshape(1, -1)
        if x.ndim != 2 or x.shape[1] != dim:
            cols = x.shape[1] if x.ndim == 2 else x.shape
            raise ValueError(f"{name}: {cols} columns, expected {name[:-1]}_dim = {dim}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name}: contains NaN or infinite values")
        return x

    def __call__(self, states, actions) -> np.ndarray:
        """R at the rows of states (n x state_dim) and actions (n x
        action_dim); ValueError naming "states" or "actions" for wrong
        shapes or non-finite values."""
        s = self._query(states, self.state_dim, "states")
        a = self._query(actions, self.action_dim, "actions")
        if a.shape[0] != s.shape[0]:
            raise ValueError(f"actions: {a.shape[0]} rows, expected {s.shape[0]} (one per state)")
        if s.shape[0] == 0:
            return np.zeros(0)
        o = self.options
        q = self._scale(s, a, 1.0 / o.state_bandwidth, 1.0 / o.action_bandwidth)
        d2, idx = self._search(self._tree, q, self._k_query)
        k = self._k
        w = np.exp(-0.5 * (d2[:, :k] - d2[:, :1]))
        r_hat = (w * self.values[idx[:, :k]]).sum(axis=1) / w.sum(axis=1)
        if not self._k_p:
            return r_hat
        span = self.reward_max - self.reward_min
        r_bar = np.clip((r_hat - self.reward_min) / span, 0.0, 1.0) if span > 0 else np.zeros_like(r_hat)
        if self._shared:
            p = np.exp(-0.5 * d2[:, :self._k_p] * self._penalty_scale).sum(axis=1)
        else:
            inv_p = 1.0 / o.penalty_bandwidth
            pd2, _ = self._search(self._penalty_tree, self._scale(s, a, inv_p, inv_p), self._k_p)
            p = np.exp(-0.5 * pd2).sum(axis=1)
        p_bar = np.minimum(1.0, p / self.penalty_normalizer)
        return o.alpha * r_bar + (1.0 - o.alpha) * p_bar

    def __repr__(self):
        return (f"KnnRewardModel({self.num_support} support pairs, state_dim={self.state_dim}, "
                f"action_dim={self.action_dim}, {self.options})")


def _tree(points):
    """A cKDTree for many small-k queries: sliding-midpoint splits
    (balanced_tree=False) and 16-point leaves. On a 1e4-point 2-D support
    (bench/python_reward_model_bench.py, docs/benchmarks.md) queries away
    from the data run 2x faster than with scipy's defaults and queries near
    it 15% slower."""
    from scipy.spatial import cKDTree  # python3-scipy
    return cKDTree(points, leafsize=16, balanced_tree=False, compact_nodes=False)


def _positive(value, path) -> float:
    v = _finite(value, path)
    if not v > 0:
        raise FormatError(f"{path}: must be > 0, got {v:g}")
    return v
