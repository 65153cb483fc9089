"""The state features CSV (core/formats/csv.h ReadStateFeatures)."""
from __future__ import annotations

import os
from typing import Dict, List

import numpy as np

from crirl.formats.csv_lexer import (_csv_lines, _field_error, _header, _looks_numeric, _parse_finite,
                                     _parse_int32, _quote, _split)
from crirl.formats.dataset import FormatError


def read_features(path: str, num_states: int = 0) -> np.ndarray:
    """The state features CSV (`state,f0,f1,...`, one row per state id
    0..S-1 in any order; docs/file-formats.md) as an S x F float64 array.
    S is num_states when > 0, else max id + 1. FormatError with the C++
    reader's message (core/formats/csv.h ReadStateFeatures) otherwise."""
    if not os.path.exists(path):
        raise FileNotFoundError(f"cannot open {path}: No such file or directory")
    lines = _csv_lines(path)
    header_line, header = _header(path, lines)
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
