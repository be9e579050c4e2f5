"""Helpers shared by the command modules: JSON output and vector arguments."""

from __future__ import annotations

import json
import sys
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


def parse_vector(text: str, n: int, name: str) -> np.ndarray:
    """Parse ``"x,y,z"`` into a float vector of length ``n``; errors name the argument ``name``."""
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise VinkitError(f"{name} expects {n} comma-separated numbers, got {text!r}") from None
    if values.size != n or not np.all(np.isfinite(values)):
        raise VinkitError(f"{name} expects {n} finite comma-separated numbers, got {text!r}")
    return values
