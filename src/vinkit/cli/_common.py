"""Helpers shared by the command modules: JSON output and vector arguments."""

from __future__ import annotations

import json
import sys
from decimal import Decimal, InvalidOperation
from typing import Any

import numpy as np

from vinkit.errors import VinkitError


def to_jsonable(obj: Any) -> Any:
    """Convert numpy arrays/scalars (recursively) to plain lists/floats; NaN/inf become None."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        value = float(obj)
        return value if np.isfinite(value) else None
    return obj


def emit_json(obj: Any) -> None:
    """Print ``obj`` as indented JSON on stdout."""
    json.dump(to_jsonable(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")


def write_timing_csv(path: str, t_ns: np.ndarray, timing: dict[str, np.ndarray], keys: tuple[str, ...]) -> None:
    """Per-frame stage times [s] of a run as CSV: ``timestamp_ns`` then ``<stage>_s`` per key."""
    cols = np.column_stack([t_ns] + [timing[k] for k in keys])
    np.savetxt(path, cols, delimiter=",", fmt=["%d"] + ["%.6f"] * len(keys),
               header="timestamp_ns," + ",".join(f"{k}_s" for k in keys), comments="")


def finish_run(summary: dict, as_json: bool, line: str) -> int:
    """End an estimator command: the summary as JSON, or ``line`` and the summary's warnings."""
    if as_json:
        emit_json(summary)
        return 0
    print(line)
    for w in summary["warnings"]:
        print(f"warning: {w}")
    return 0


def parse_vector(text: str, n: int, name: str) -> np.ndarray:
    """Parse ``"x,y,z"`` into a float vector of length ``n``; errors name the argument ``name``."""
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise VinkitError(f"{name} expects {n} comma-separated numbers, got {text!r}") from None
    if values.size != n or not np.all(np.isfinite(values)):
        raise VinkitError(f"{name} expects {n} finite comma-separated numbers, got {text!r}")
    return values


def parse_time(text: str, first_ns: int, name: str) -> tuple[float, Decimal]:
    """One time convention for every command: ``text`` [s] is an absolute timestamp (the CSV's
    nanoseconds / 1e9, exact decimal) when it is at least the recording's first timestamp
    ``first_ns``, else seconds from that first timestamp. Returns ``(seconds from the start,
    absolute seconds)``; the commands echo both."""
    try:
        value = Decimal(str(text).strip())
    except InvalidOperation:
        raise VinkitError(f"{name} expects a time in seconds, got {text!r}") from None
    if not value.is_finite():
        raise VinkitError(f"{name} expects a finite time in seconds, got {text!r}")
    first = Decimal(int(first_ns)) / Decimal(10**9)
    absolute = value if value >= first else first + value
    if absolute < first:
        raise VinkitError(f"{name} {text} s lies before the recording's start ({first} s, or 0 s from it)")
    return float(absolute - first), absolute
