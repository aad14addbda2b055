"""Shared machinery of the readers: the error type, text loading and the numeric block parser.

Every reader loads a file with :func:`load_text` (``.gz`` transparent, BOM and CRLF accepted,
binary files refused), splits header from data itself, and hands the data lines to
:func:`parse_block`.  The block parser tries one fast bulk parse (``pandas.read_csv``) and, when
that fails or yields a missing value, re-parses line by line to report the exact line and column
of the first bad cell.  Nothing is dropped or guessed: a short row, an empty cell, a text cell
or a truncated last line is a :class:`ShotReadError`.
"""
from __future__ import annotations

import gzip
import io
import math
import re
import zlib
from pathlib import Path

import numpy as np

from .._files import atomic_write  # noqa: F401  (re-exported for the writers)

__all__ = ["ShotReadError", "OVER_RANGE", "load_text", "parse_block", "parse_number", "check_time",
           "check_interval", "atomic_write", "open_bytes", "NUMERIC_RE"]

#: Magnitude from which an instrument value means over-range (Keysight/Tektronix write 9.9E37, 9.91E37).
OVER_RANGE = 9.9e37

_INF_TOKENS = {"inf": math.inf, "+inf": math.inf, "-inf": -math.inf, "infinity": math.inf,
               "+infinity": math.inf, "-infinity": -math.inf, "\u221e": math.inf, "+\u221e": math.inf,
               "-\u221e": -math.inf, "overrange": math.inf, "+overrange": math.inf,
               "-overrange": -math.inf}

_TEXT_BYTES = bytes(range(32, 256)) + b"\t\n\r"

NUMERIC_RE = re.compile(r"^\s*[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\s*$")


class ShotReadError(ValueError):
    """A shot file that cannot be read: names the file, the line (1-based) and column (1-based).

    Attributes
    ----------
    path : str
        The file (as given).
    line : int or None
        1-based line number in the file (after decompression), when the problem is on one line.
    column : int or None
        1-based column (field) number, when the problem is in one cell.
    reason : str
        What was wrong and what was expected, without the location prefix.
    """

    def __init__(self, path, reason: str, line: int | None = None, column: int | None = None):
        self.path = str(path)
        self.line = line
        self.column = column
        self.reason = reason
        where = self.path
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column}"
        super().__init__(f"{where}: {reason}")


def open_bytes(path) -> bytes:
    """Raw bytes of `path`, gunzipped when the name ends in ``.gz`` (or the content is gzip)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except IsADirectoryError as e:
        raise ShotReadError(path, "is a folder, expected a shot file") from e
    if raw[:2] == b"\x1f\x8b":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError, zlib.error) as e:
            raise ShotReadError(path, f"gzip data is damaged or truncated ({e})") from e
    elif str(path).lower().endswith(".gz"):
        raise ShotReadError(path, "name ends in .gz but the content is not gzip data")
    return raw


def load_text(path, raw: bytes | None = None) -> str:
    """Decoded text of a shot file (BOM removed, UTF-8 or else Latin-1), refusing binary content.

    Raises
    ------
    ShotReadError
        For an empty file, a binary file (NUL bytes or control characters) or a file whose last
        line has no line end (a truncated write).
    """
    if raw is None:
        raw = open_bytes(path)
    if not raw.strip():
        raise ShotReadError(path, "file is empty, expected a header and data lines")
    head = raw[:4096]
    if head.translate(None, _TEXT_BYTES):       # any control byte other than tab, LF, CR
        raise ShotReadError(path, "looks like a binary file (control bytes in the first 4 kB), "
                                  "expected a text export (CSV/LVM) or a TDMS file")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    if text and text[-1] not in "\r\n":
        n = text.count("\n") + 1
        raise ShotReadError(path, "last line has no line end: the file looks truncated "
                                  "(expected every line, the last included, to end with a newline)", line=n)
    return text


def parse_number(cell: str, decimal: str = ".") -> float:
    """One cell as float: decimal point or comma, instrument over-range tokens; ValueError otherwise."""
    s = cell.strip()
    key = s.lower()
    if key in _INF_TOKENS:
        return _INF_TOKENS[key]
    if decimal != ".":
        if "." in s:
            raise ValueError("a '.' in a file using decimal commas")
        s = s.replace(decimal, ".")
    if not NUMERIC_RE.match(s):
        raise ValueError("not a number")
    return float(s)


def _describe(cell: str) -> str:
    c = cell.strip()
    if not c:
        return "empty cell"
    return f"{c[:40]!r}"


def parse_block(path, lines, first_line: int, n_fields: int, usecols, *, sep: str = ",",
                decimal: str = ".", allow_extra_empty: bool = True, names=None, named: int | None = None
                ) -> np.ndarray:
    """Parse data lines into a float64 array of shape (n_rows, len(usecols)).

    Parameters
    ----------
    path : str or Path
        The file (for error messages).
    lines : list of str, or str
        Data lines without line ends (no trailing blank lines), or the data block as one string
        (lines ending in newlines; trailing blank lines are ignored).
    first_line : int
        1-based file line number of the first data line.
    n_fields : int
        Number of fields every row must have.
    usecols : sequence of int
        0-based fields to parse as numbers.
    sep, decimal : str
        Field separator and decimal mark.
    allow_extra_empty : bool
        Accept empty fields beyond `n_fields` (a trailing separator).
    names : sequence of str, optional
        Column names for messages.
    named : int, optional
        Number of leading fields the header names; fields after them (a trailing separator) must be
        empty in every row, so that no value is silently left out.

    Returns
    -------
    ndarray, shape (n_rows, len(usecols)), float64
        Values with instrument over-range (|x| >= 9.9e37, infinity tokens) as +-inf.

    Raises
    ------
    ShotReadError
        At the first bad line: wrong field count, empty or non-numeric cell, NaN.
    """
    usecols = list(usecols)
    if isinstance(lines, str):
        block = lines
        if "\r" in block:
            block = block.replace("\r\n", "\n").replace("\r", "\n")
        block = block.rstrip(" \t\n" if sep != "\t" else " \n")
        n_rows = block.count("\n") + 1 if block else 0
        lines_list = None
    else:
        lines_list = lines
        block = "\n".join(lines)
        n_rows = len(lines)
    if n_rows == 0:
        raise ShotReadError(path, "no data lines after the header", line=first_line)
    if named is not None and n_fields > named:
        _check_unnamed_empty(path, lines_list if lines_list is not None else block.split("\n"), first_line, named,
                             sep)
    arr = None
    if block.count(sep) == n_rows * (n_fields - 1):      # every row has exactly n_fields fields
        try:
            import pandas as pd      # lazy: pandas (~0.4 s) only when a text block is parsed
            arr = pd.read_csv(io.StringIO(block), sep=sep, header=None, names=list(range(n_fields)),
                              usecols=usecols, dtype=np.float64, decimal=decimal, skip_blank_lines=False,
                              engine="c", index_col=False).to_numpy(dtype=np.float64)
        except Exception:       # any parse problem: located line by line below
            arr = None
        if arr is not None and (arr.shape[0] != n_rows or np.isnan(arr).any()):
            arr = None
        if arr is not None and decimal != "." and "." in block:
            arr = None          # a stray '.' in a decimal-comma file: let the careful parser name it
    if arr is None:
        if lines_list is None:
            lines_list = block.split("\n")
        arr = _parse_careful(path, lines_list, first_line, n_fields, usecols, sep, decimal, allow_extra_empty,
                             names)
    big = np.abs(arr) >= OVER_RANGE
    if big.any():
        arr[big] = np.copysign(np.inf, arr[big])
    return arr


def _check_unnamed_empty(path, lines, first_line, named, sep):
    strip = sep + " \t\r"
    for i, ln in enumerate(lines):
        rest = ln.split(sep, named)
        if len(rest) > named and rest[named].strip(strip):
            extra = rest[named].split(sep)
            k = next(j for j, c in enumerate(extra) if c.strip())
            col = named + 1 + k
            raise ShotReadError(path, f"field {col} holds {_describe(extra[k])}, but the header names only {named} "
                                      "columns; expected nothing (or empty fields) after them", line=first_line + i,
                                column=col)


def _parse_careful(path, lines, first_line, n_fields, usecols, sep, decimal, allow_extra_empty, names):
    out = np.empty((len(lines), len(usecols)), dtype=np.float64)
    for i, ln in enumerate(lines):
        fields = ln.split(sep)
        lineno = first_line + i
        if not ln.strip():
            raise ShotReadError(path, f"blank line inside the data, expected {n_fields} fields", line=lineno)
        if len(fields) < n_fields:
            raise ShotReadError(path, f"{len(fields)} fields, expected {n_fields} (separator {sep!r}); "
                                      "a short or truncated row", line=lineno, column=len(fields))
        if len(fields) > n_fields and not (allow_extra_empty and all(not f.strip() for f in fields[n_fields:])):
            raise ShotReadError(path, f"{len(fields)} fields, expected {n_fields} (separator {sep!r})",
                                line=lineno, column=n_fields + 1)
        for j, c in enumerate(usecols):
            try:
                v = parse_number(fields[c], decimal)
            except ValueError:
                col = names[j] if names is not None else None
                what = f" ({col})" if col else ""
                raise ShotReadError(path, f"{_describe(fields[c])}{what} is not a number, expected a value "
                                          f"with decimal mark {decimal!r}", line=lineno, column=c + 1) from None
            if math.isnan(v):
                raise ShotReadError(path, "NaN value, expected a number", line=lineno, column=c + 1)
            out[i, j] = v
    return out


def check_time(path, t: np.ndarray, first_line: int | None, column: int | None = 1, line_of=None) -> None:
    """Time axis must be finite and strictly increasing; the error names the offending line.

    `line_of(i)` maps a sample index to its file line (default ``first_line + i``).
    """
    def where(i):
        if line_of is not None:
            return line_of(i)
        return None if first_line is None else first_line + i
    fin = np.isfinite(t)
    if not fin.all():
        i = int(np.argmin(fin))
        raise ShotReadError(path, f"time value {t[i]!r} is not finite, expected a finite time", line=where(i),
                            column=column)
    if t.size >= 2:
        d = np.diff(t)
        bad = ~(d > 0)
        if bad.any():
            i = int(np.argmax(bad)) + 1
            kind = "repeats" if d[i - 1] == 0 else "goes backwards from"
            raise ShotReadError(path, f"time {t[i]!r} s {kind} the previous sample ({t[i - 1]!r} s), "
                                      "expected a strictly increasing time column", line=where(i), column=column)


def check_interval(path, t: np.ndarray, dt_header: float, *, rtol: float = 1e-3, what: str = "sample interval",
                   line: int | None = None) -> None:
    """Compare the header's sample interval with the time column's mean step (relative tolerance `rtol`)."""
    if t.size < 2 or not dt_header:
        return
    dt = (t[-1] - t[0]) / (t.size - 1)
    if not math.isfinite(dt_header) or dt_header <= 0 or abs(dt - dt_header) > rtol * abs(dt_header):
        raise ShotReadError(path, f"header {what} {dt_header!r} s disagrees with the time column "
                                  f"(mean step {dt!r} s, tolerance {rtol:g} relative)", line=line)


def split_lines(text: str) -> list[str]:
    """Lines without line ends (CRLF, LF or CR), dropping trailing blank lines."""
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    return lines
