"""``features.csv``: feature tracks written by the simulator and the KLT tracker alike.

Header ``timestamp_ns,cam_id,feature_id,u,v,x_norm,y_norm``. ``u, v`` are pixels (may be ``nan``
when only normalized coordinates are known, e.g. for third-party tracks); ``x_norm, y_norm`` are
undistorted normalized coordinates in the camera frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vinkit.datasets.types import FeatureTracks
from vinkit.errors import VinkitError

HEADER = "timestamp_ns,cam_id,feature_id,u,v,x_norm,y_norm"


def read_features_csv(path: str | Path) -> FeatureTracks:
    """Read ``features.csv``; rows must be grouped by non-decreasing timestamp."""
    path = Path(path)
    if not path.is_file():
        raise VinkitError(f"features file not found (expected header {HEADER})", source=path)
    with path.open(encoding="utf-8", errors="replace") as fh:
        header = fh.readline().strip().lstrip("#").replace(" ", "")
        if header != HEADER:
            raise VinkitError(f"unexpected header {header!r} (expected {HEADER})", path, 1)
        lines = fh.read().splitlines()
    n = len(lines)
    ints = np.zeros((n, 3), dtype=np.int64)
    floats = np.zeros((n, 4))
    for i, line in enumerate(lines):
        fields = line.split(",")
        if len(fields) != 7:
            raise VinkitError(f"expected 7 columns ({HEADER}), found {len(fields)}", path, i + 2)
        try:
            ints[i] = [int(f) for f in fields[:3]]
            floats[i] = [float(f) for f in fields[3:]]
        except ValueError:
            raise VinkitError(f"non-numeric field in {line!r} (expected {HEADER})", path, i + 2) from None
        if not np.all(np.isfinite(floats[i, 2:])):
            raise VinkitError("x_norm/y_norm must be finite", path, i + 2)
    back = np.flatnonzero(np.diff(ints[:, 0]) < 0)
    if back.size:
        raise VinkitError("timestamp goes backwards (expected rows sorted by time)", path, int(back[0]) + 3)
    return FeatureTracks(ints[:, 0], ints[:, 1].astype(int), ints[:, 2], floats[:, :2], floats[:, 2:])


def write_features_csv(path: str | Path, tracks: FeatureTracks) -> None:
    """Write ``tracks`` to ``path`` sorted by time (stable, so per-frame order is kept)."""
    order = np.argsort(tracks.t_ns, kind="stable")
    with Path(path).open("w") as fh:
        fh.write(HEADER + "\n")
        for k in order:
            u, v = tracks.uv[k]
            x, y = tracks.xy[k]
            fh.write(f"{tracks.t_ns[k]},{tracks.cam_id[k]},{tracks.feature_id[k]},"
                     f"{u:.17g},{v:.17g},{x:.17g},{y:.17g}\n")


LANDMARKS_HEADER = "feature_id,x,y,z"


def write_landmarks_csv(path: str | Path, points_W: np.ndarray) -> None:
    """Write true landmark positions ``p_W`` [m], one row per feature id (row index = id)."""
    with Path(path).open("w") as fh:
        fh.write(LANDMARKS_HEADER + "\n")
        for i, (x, y, z) in enumerate(np.asarray(points_W, dtype=float)):
            fh.write(f"{i},{x:.17g},{y:.17g},{z:.17g}\n")


def read_landmarks_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read ``landmarks.csv`` (``feature_id,x,y,z``): returns ``(feature_id (N,), p_W (N, 3))``."""
    from vinkit.datasets.table import read_numeric_table

    path = Path(path)
    if path.is_file():
        header = path.open(encoding="utf-8", errors="replace").readline().strip()
        if header != LANDMARKS_HEADER:
            raise VinkitError(f"unexpected header {header!r} (expected {LANDMARKS_HEADER})", path, 1)
    table = read_numeric_table(path, 4, LANDMARKS_HEADER, int_first_column=True, skip_first_line=True)
    return table.first, table.values
