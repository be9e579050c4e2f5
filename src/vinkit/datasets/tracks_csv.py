"""The real-tracks CSV of ``../shared/data/euroc_v101_tracks30s`` (monocular tracks + raw IMU).

Rows (``row_type`` column): ``imu`` (``t_abs, t_rel, seq, gx..az`` raw gyro/accel in the IMU
frame), ``vision_feature`` (``t_abs, t_rel, frame_idx, landmark_id, u_norm, v_norm``: cam0
undistorted normalized coordinates, landmark ids as track ids) and ``meta`` (``key, value``:
intrinsics ``camera_fx..cy`` and the camera pose in the IMU frame ``T_ci_*``, which is EuRoC's
``T_BS`` of cam0: its translation is the camera origin in the IMU frame).
Times are taken from ``t_rel`` relative to ``t0_abs`` so float64 keeps microsecond resolution.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vinkit.datasets.types import FeatureTracks, ImuData
from vinkit.errors import VinkitError
from vinkit.geometry.quaternion import quat_to_rot
from vinkit.geometry.se3 import make_T
from vinkit.sensors import CameraCalibration

_META_REQUIRED = ("t0_abs", "camera_fx", "camera_fy", "camera_cx", "camera_cy",
                  "T_ci_tx", "T_ci_ty", "T_ci_tz", "T_ci_qw", "T_ci_qx", "T_ci_qy", "T_ci_qz")
_COLUMNS = ("row_type", "t_rel", "frame_idx", "landmark_id", "gx", "gy", "gz", "ax", "ay", "az", "u_norm", "v_norm",
            "key", "value")


@dataclass
class TracksRecording:
    """IMU + monocular feature tracks + cam0 calibration, times relative to ``t_origin_ns``."""

    imu: ImuData
    features: FeatureTracks
    calib: CameraCalibration
    t_origin_ns: int
    meta: dict[str, str]


def _float(row: dict, key: str, path: Path, line: int) -> float:
    try:
        value = float(row[key])
    except (TypeError, ValueError):
        raise VinkitError(f"column {key!r} must be a number, got {row[key]!r}", path, line) from None
    if not np.isfinite(value):
        raise VinkitError(f"column {key!r} is not finite", path, line)
    return value


def _meta_number(meta: dict[str, str], key: str, path: Path) -> float:
    try:
        value = float(meta[key])
    except (TypeError, ValueError):
        value = float("nan")
    if not np.isfinite(value):
        raise VinkitError(f"meta {key} = {meta[key]!r} is not a finite number", source=path)
    return value


def load_tracks_csv(path: str | Path) -> TracksRecording:
    """Read the eqvio-style tracks CSV (see module docstring) into vinkit's containers.

    Pixel coordinates are not in the file: ``features.uv`` is NaN and ``xy`` holds the given
    normalized coordinates; the calibration has ``distortion_model='none'``.
    """
    path = Path(path)
    if not path.is_file():
        raise VinkitError("tracks CSV not found", source=path)
    imu_rows: list[list[float]] = []
    feat_t: list[float] = []
    feat_id: list[int] = []
    feat_xy: list[tuple[float, float]] = []
    meta: dict[str, str] = {}
    with path.open(newline="", encoding="utf-8", errors="replace") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in _COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise VinkitError(f"header lacks columns {missing}", path, 1)
        for line, row in enumerate(reader, start=2):
            kind = row["row_type"]
            if kind == "imu":
                imu_rows.append([_float(row, k, path, line)
                                 for k in ("t_rel", "gx", "gy", "gz", "ax", "ay", "az")])
            elif kind == "vision_feature":
                feat_t.append(_float(row, "t_rel", path, line))
                feat_id.append(int(_float(row, "landmark_id", path, line)))
                feat_xy.append((_float(row, "u_norm", path, line), _float(row, "v_norm", path, line)))
            elif kind == "meta":
                meta[row["key"]] = row["value"]
            else:
                raise VinkitError(f"unknown row_type {kind!r} (expected imu|vision_feature|meta)",
                                  path, line)
    absent = [k for k in _META_REQUIRED if k not in meta]
    if absent:
        raise VinkitError(f"meta rows lack keys {absent}", source=path)
    if not imu_rows or not feat_t:
        raise VinkitError("expected both imu and vision_feature rows", source=path)
    m = {k: _meta_number(meta, k, path) for k in _META_REQUIRED}
    if not abs(m["t0_abs"]) < 9.2e9:  # seconds that fit an int64 of nanoseconds
        raise VinkitError(f"meta t0_abs = {meta['t0_abs']!r} s does not fit a nanosecond timestamp", source=path)
    if not (m["camera_fx"] > 0 and m["camera_fy"] > 0):
        raise VinkitError(f"meta camera_fx/camera_fy must be > 0, got {meta['camera_fx']!r}, {meta['camera_fy']!r}",
                          source=path)
    origin = int(round(m["t0_abs"] * 1e9))
    imu_arr = np.asarray(imu_rows)
    if np.any(np.diff(imu_arr[:, 0]) <= 0):
        raise VinkitError("imu rows: t_rel repeats or goes backwards", source=path)
    t_ns = origin + np.round(np.asarray(feat_t) * 1e9).astype(np.int64)
    if np.any(np.diff(t_ns) < 0):
        raise VinkitError("vision_feature rows: t_rel goes backwards", source=path)
    try:
        R_BS = quat_to_rot([m["T_ci_qw"], m["T_ci_qx"], m["T_ci_qy"], m["T_ci_qz"]])
    except ValueError:
        raise VinkitError("meta T_ci_q* is not a quaternion of non-zero norm", source=path) from None
    calib = CameraCalibration(
        intrinsics=(m["camera_fx"], m["camera_fy"], m["camera_cx"], m["camera_cy"]),
        distortion_model="none", distortion=(), resolution=(752, 480),
        T_BS=make_T(R_BS, [m["T_ci_tx"], m["T_ci_ty"], m["T_ci_tz"]]),
    )
    n = len(feat_t)
    features = FeatureTracks(t_ns, np.zeros(n, dtype=int), np.asarray(feat_id, dtype=np.int64),
                             np.full((n, 2), np.nan), np.asarray(feat_xy))
    imu = ImuData(imu_arr[:, 0], imu_arr[:, 1:4], imu_arr[:, 4:7], origin)
    return TracksRecording(imu, features, calib, origin, meta)
