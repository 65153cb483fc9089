"""Demonstrations as numpy arrays, read from the formats crirl's CLI reads
(docs/file-formats.md): crirl CSV / TSV (with column renames), Minari and
D4RL HDF5 (h5py, optional), imitation's npz and JSONL, plus the state
features CSV. Each reader is a port of its C++ counterpart in core/formats
(the reference), one module each: the same files are accepted and refused,
with the same messages, raised as FormatError (a ValueError).
tests/python/bad_files.py is one table of files that
tests/python/test_formats.py reads both ways.
"""
from __future__ import annotations

import os
from typing import Dict, Optional

from crirl.formats.csv_dataset import _read_csv
from crirl.formats.dataset import Dataset, FormatError, _Options
from crirl.formats.features import read_features
from crirl.formats.hdf5_dataset import _read_hdf5
from crirl.formats.jsonl_dataset import _read_jsonl
from crirl.formats.npz_dataset import _read_npz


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
            raise FormatError(f'--format: "{name}" is not one of auto, csv, tsv, hdf5, minari, d4rl, npz, jsonl')
        if _FORMAT_NAMES[name] != "auto":
            return _FORMAT_NAMES[name]
    if os.path.isdir(path):
        return "hdf5"  # a Minari dataset directory
    ext = os.path.splitext(path)[1].lower()
    if ext not in _EXTENSIONS:
        raise FormatError(f'{path}: cannot tell the format from the extension "{ext}"; '
                          "pass --format csv|tsv|hdf5|npz|jsonl")
    return _EXTENSIONS[ext]


def read(path: str, format: Optional[str] = None, columns: Optional[Dict[str, str]] = None,
         num_states: int = 0, num_actions: int = 0, gamma: Optional[float] = None,
         kind: str = "auto", obs_key: str = "", absorbing_state: int = -1) -> Dataset:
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
    or 0.99. kind: auto | finite | continuous (--kind). A directory is a
    Minari dataset (data/metadata.json + data/main_data.hdf5, or Minari
    0.4's data/main_data.hdf5 alone). obs_key: the key of a Dict
    observation space to read (--obs-key; HDF5 observations/<key>).
    absorbing_state: the absorbing state the caller adds (--absorbing-state):
    num_states may then be one more than a file's Discrete(n) when
    absorbing_state == n (Taxi-v3's Discrete(500) as crirl's 501-state Taxi:
    num_states=501, absorbing_state=500)."""
    fmt = _format_of(path, format)
    if kind not in ("auto", "finite", "continuous"):
        raise ValueError(f"kind: {kind!r} is not one of auto, finite, continuous")
    columns = dict(columns or {})
    if columns and fmt in ("hdf5", "npz"):
        field, name = next(iter(columns.items()))
        raise FormatError(f"--column {field}={name}: {fmt} files have fixed keys; "
                          "--column applies to csv, tsv and jsonl")
    if obs_key and fmt != "hdf5":
        raise FormatError(f"--obs-key {obs_key}: {fmt} files have no Dict observations; --obs-key applies to hdf5")
    if not os.path.isfile(path) and not (fmt == "hdf5" and os.path.isdir(path)):
        raise FileNotFoundError(f"{path}: cannot open (no such file)")
    options = _Options(num_states=num_states or 0, num_actions=num_actions or 0, gamma=gamma or 0.0,
                       kind=kind, columns=columns, observation_key=obs_key or "",
                       absorbing_state=-1 if absorbing_state is None else int(absorbing_state))
    reader = {"csv": _read_csv, "tsv": _read_csv, "hdf5": _read_hdf5, "npz": _read_npz, "jsonl": _read_jsonl}
    d = reader[fmt](path, fmt, options)
    if kind == "finite" and not d.finite:
        raise FormatError(f"{path}: continuous data, but --kind finite")
    return d


__all__ = ["Dataset", "FormatError", "read", "read_features"]
