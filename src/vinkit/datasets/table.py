"""Validated reading of numeric text tables (CSV and whitespace), with errors that name file and line."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vinkit.errors import VinkitError

_SPLIT_WS = re.compile(r"[\s]+")


@dataclass
class Table:
    """Rows of a numeric table: ``first`` column, the ``values`` of the others, file ``lines``."""

    first: np.ndarray
    values: np.ndarray
    lines: np.ndarray
    path: Path

    def check_increasing(self, what: str = "timestamps") -> None:
        """Raise :class:`VinkitError` naming the line where ``first`` repeats or goes backwards."""
        d = np.diff(self.first)
        bad = np.flatnonzero(d <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            kind = "repeats" if d[bad[0]] == 0 else "goes backwards"
            raise VinkitError(
                f"{what} {kind} ({self.first[i - 1]} then {self.first[i]}); expected strictly "
                "increasing",
                self.path,
                int(self.lines[i]),
            )


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return _SPLIT_WS.split(line.strip())
    return [f.strip() for f in line.strip().rstrip(delimiter).split(delimiter)]


def read_numeric_table(
    path: str | Path,
    n_cols: int | tuple[int, int],
    what: str,
    delimiter: str | None = ",",
    int_first_column: bool = False,
    skip_first_line: bool = False,
) -> Table:
    """Read a numeric table, skipping ``#`` comments and blank lines.

    Args:
        path: the file.
        n_cols: exact column count, or ``(min, max)`` inclusive; every row must have as many
            columns as the first data row.
        what: what the columns are, used in error messages (e.g. ``"timestamp [ns] + 6 IMU values"``).
        delimiter: ``","`` for CSV, ``None`` for whitespace.
        int_first_column: parse column 0 as an exact int64 (nanosecond timestamps).
        skip_first_line: the first line is a header without ``#``.

    Returns:
        a :class:`Table`: column 0 (int64 or float), the other columns as float (N, k),
        and the file line number of each row.

    Raises:
        VinkitError: missing file; a line with the wrong column count, a non-numeric or non-finite
            field; the message names ``path:line`` and what was expected.
    """
    path = Path(path)
    if not path.is_file():
        raise VinkitError(f"file not found (expected {what})", source=path)
    lo, hi = (n_cols, n_cols) if isinstance(n_cols, int) else n_cols
    expected = f"{lo}" if lo == hi else f"{lo} to {hi}"
    first: list[float] = []
    rows: list[list[float]] = []
    lines: list[int] = []
    with path.open("r", encoding="utf-8", errors="replace") as fh:
        for lineno, raw in enumerate(fh, start=1):
            line = raw.strip()
            if not line or line.startswith("#") or line.startswith("%") or (skip_first_line and lineno == 1):
                continue
            fields = _split(line, delimiter)
            if not lo <= len(fields) <= hi or (rows and len(fields) != len(rows[0]) + 1):
                if rows and lo != hi:
                    expected = f"{len(rows[0]) + 1} (as on line {lines[0]})"
                raise VinkitError(
                    f"expected {expected} columns ({what}), found {len(fields)}", path, lineno
                )
            head = _parse(fields[0], int_first_column, what, path, lineno)
            values = [_parse(f, False, what, path, lineno) for f in fields[1:]]
            first.append(head)
            rows.append(values)
            lines.append(lineno)
    if not rows:
        raise VinkitError(f"no data rows (expected {what})", source=path)
    dtype = np.int64 if int_first_column else float
    values_arr = np.asarray(rows, dtype=float)
    finite = np.isfinite(values_arr).all(axis=1) & np.isfinite(np.asarray(first, dtype=float))
    if not finite.all():
        lineno = lines[int(np.argmin(finite))]
        raise VinkitError(f"NaN or infinite value (expected finite {what})", path, lineno)
    return Table(np.asarray(first, dtype=dtype), values_arr, np.asarray(lines), path)


#: Integer first columns are nanosecond timestamps held as int64: beyond this they cannot be.
_INT64_MAX = 2**63 - 1


def parse_int64(field: str, what: str, path: Path, lineno: int) -> int:
    """``field`` as an exact int64 (a nanosecond timestamp); :class:`VinkitError` naming the line."""
    return int(_parse(field, True, what, path, lineno))


def _parse(field: str, as_int: bool, what: str, path: Path, lineno: int) -> float:
    try:
        value = int(field) if as_int else float(field)
    except ValueError:
        kind = "an integer" if as_int else "a number"
        raise VinkitError(f"field {field!r} is not {kind} (expected {what})", path, lineno) from None
    if as_int and not -_INT64_MAX <= value <= _INT64_MAX:
        raise VinkitError(f"integer {field} is out of range (a nanosecond timestamp fits in 64 bits, "
                          f"|t| <= {_INT64_MAX}; expected {what})", path, lineno)
    return value
