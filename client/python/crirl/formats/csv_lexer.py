"""The CSV lexer of core/formats/csv_lexer.h: lines trimmed, blank and '#'
lines skipped, a UTF-8 BOM dropped, fields split at ',' and trimmed, the
integer and real parsers and their messages, and FieldError's form
"<source>:<line>:<column> (<name>): <what>"."""
from __future__ import annotations

import re
from typing import List, Tuple

import numpy as np

from crirl.formats.dataset import FormatError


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


def _header(path: str, lines) -> Tuple[int, List[str]]:
    """(line number, fields) of the header, the first of the content
    `lines`; FormatError when the file has none."""
    first = next(lines, None)
    if first is None:
        raise FormatError(f"{path}: no data rows (the file is empty)")
    line, text = first
    return line, _split(text)


def _quote(text: str) -> str:
    shown = text[:40]
    escaped = shown.encode("unicode_escape").decode("ascii").replace('"', '\\"')
    return f'"{escaped}..."' if len(text) > 40 else f'"{escaped}"'


def _field_error(source, line, column, name, what) -> FormatError:
    """FieldError of csv_lexer.h; `column` is 0-based."""
    if name:
        return FormatError(f"{source}:{line}:{column + 1} ({name}): {what}")
    return FormatError(f"{source}:{line}:{column + 1}: {what}")


def _parse_int64(text: str) -> int:
    """int, or ValueError(reason) as csv_lexer.h ParseInt64."""
    digits = _unplus(text)
    if not _INTEGER.match(digits):
        raise ValueError(f"{_quote(text)} is not an integer")
    v = int(digits)
    if not -2**63 <= v < 2**63:
        raise ValueError(f"{_quote(text)} is out of range for an integer")
    return v


_INTEGER = re.compile(r"-?[0-9]+\Z")
_REAL = re.compile(r"-?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?\Z")
_NON_FINITE = re.compile(r"-?(inf|infinity|nan)\Z", re.IGNORECASE)


def _unplus(text: str) -> str:
    """from_chars takes no '+': the lexer drops one leading '+' (not "+-")."""
    return text[1:] if len(text) > 1 and text[0] == "+" and text[1] != "-" else text


def _parse_int32(text: str) -> int:
    """int, or ValueError(reason) as csv_lexer.h ParseInt32."""
    v = _parse_int64(text)
    if not -2**31 <= v < 2**31:
        raise ValueError(f"{_quote(text)} is out of range for a 32-bit integer")
    return v


def _parse_finite(text: str) -> float:
    """float, or ValueError(reason) as csv_lexer.h ParseFiniteDouble."""
    digits = _unplus(text)
    if not _REAL.match(digits):
        if _NON_FINITE.match(digits):
            raise ValueError(f"{_quote(text)} is not a finite number")
        raise ValueError(f"{_quote(text)} is not a number")
    v = float(digits)
    if not np.isfinite(v):
        raise ValueError(f"{_quote(text)} is out of the range of a double")
    return v


def _looks_numeric(text: str) -> bool:
    return bool(text) and (text[0].isdigit() or text[0] in "-+.")
