"""Typed, time-sorted containers for the measurements every estimator consumes.

Times are float seconds relative to ``t_origin_ns`` (integer nanoseconds in the files), so that
float64 keeps sub-microsecond resolution (``../shared/CONVENTIONS.md``).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from vinkit.geometry.so3 import Array


def ns_to_s(t_ns: np.ndarray, t_origin_ns: int) -> Array:
    """Integer nanoseconds to float seconds relative to ``t_origin_ns`` (exact integer subtraction first)."""
    return (np.asarray(t_ns, dtype=np.int64) - np.int64(t_origin_ns)).astype(float) * 1e-9


def s_to_ns(t: np.ndarray, t_origin_ns: int) -> np.ndarray:
    """Float seconds relative to ``t_origin_ns`` back to integer nanoseconds (rounded)."""
    return np.int64(t_origin_ns) + np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


@dataclass
class ImuData:
    """IMU samples in the body (IMU) frame.

    Attributes:
        t: (N,) sample times [s] relative to ``t_origin_ns``, strictly increasing.
        gyro: (N, 3) measured angular velocity ``w_m`` [rad/s].
        accel: (N, 3) measured specific force ``a_m`` [m/s^2].
        t_origin_ns: absolute time [ns] of ``t = 0``.
    """

    t: Array
    gyro: Array
    accel: Array
    t_origin_ns: int = 0

    def __len__(self) -> int:
        return len(self.t)

    @property
    def t_ns(self) -> np.ndarray:
        """Absolute sample times [ns]."""
        return s_to_ns(self.t, self.t_origin_ns)

    def slice(self, t0: float, t1: float) -> ImuData:
        """Samples with ``t0 <= t <= t1`` (relative seconds)."""
        m = (self.t >= t0) & (self.t <= t1)
        return ImuData(self.t[m], self.gyro[m], self.accel[m], self.t_origin_ns)


@dataclass
class GroundTruth:
    """Ground-truth body (IMU) states; EuRoC ``state_groundtruth_estimate0`` semantics.

    Attributes:
        t: (N,) times [s] relative to ``t_origin_ns``.
        p: (N, 3) position ``p_WB`` [m].  R: (N, 3, 3) orientation ``R_WB``.
        v: (N, 3) velocity in W [m/s] (NaN when the source has none).
        bg, ba: (N, 3) gyroscope [rad/s] and accelerometer [m/s^2] biases (NaN when absent).
    """

    t: Array
    p: Array
    R: Array
    v: Array
    bg: Array
    ba: Array
    t_origin_ns: int = 0

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class FeatureTracks:
    """Point-feature observations, one row per (time, camera, feature); the ``features.csv`` format.

    Attributes:
        t_ns: (N,) int64 absolute timestamps [ns].
        cam_id: (N,) int camera index (0 = left/cam0).
        feature_id: (N,) int64 track id; a stereo match has the same id in cam 0 and cam 1.
        uv: (N, 2) pixel coordinates (origin at the centre of the top-left pixel); NaN if unknown.
        xy: (N, 2) undistorted normalized coordinates ``(x/z, y/z)`` in the camera frame.
    """

    t_ns: np.ndarray
    cam_id: np.ndarray
    feature_id: np.ndarray
    uv: Array
    xy: Array

    def __len__(self) -> int:
        return len(self.t_ns)

    @property
    def timestamps_ns(self) -> np.ndarray:
        """Sorted unique frame timestamps [ns]."""
        return np.unique(self.t_ns)

    def select(self, mask: np.ndarray) -> FeatureTracks:
        """Rows where ``mask`` is true."""
        return FeatureTracks(
            self.t_ns[mask], self.cam_id[mask], self.feature_id[mask], self.uv[mask], self.xy[mask]
        )

    def frames(self) -> Iterator[tuple[int, FeatureTracks]]:
        """Yield ``(timestamp_ns, rows of that frame)`` in time order (rows sorted by time first)."""
        if len(self.t_ns) == 0:
            return
        order = np.argsort(self.t_ns, kind="stable")
        sorted_tracks = self.select(order)
        cuts = np.flatnonzero(np.diff(sorted_tracks.t_ns)) + 1
        starts = np.concatenate([[0], cuts])
        ends = np.concatenate([cuts, [len(order)]])
        for s, e in zip(starts, ends, strict=True):
            yield int(sorted_tracks.t_ns[s]), sorted_tracks.select(slice(s, e))

    @staticmethod
    def concatenate(parts: list[FeatureTracks]) -> FeatureTracks:
        """Rows of all ``parts`` in order."""
        if not parts:
            return FeatureTracks(
                np.zeros(0, np.int64), np.zeros(0, int), np.zeros(0, np.int64),
                np.zeros((0, 2)), np.zeros((0, 2)),
            )
        return FeatureTracks(
            np.concatenate([p.t_ns for p in parts]),
            np.concatenate([p.cam_id for p in parts]),
            np.concatenate([p.feature_id for p in parts]),
            np.concatenate([p.uv for p in parts]),
            np.concatenate([p.xy for p in parts]),
        )


@dataclass
class PoseTrajectory:
    """A timed sequence of body poses ``(R_WB, p_WB)``; what estimators write and ``eval`` reads.

    Attributes: ``t`` (N,) [s] (absolute seconds for TUM files), ``p`` (N, 3), ``R`` (N, 3, 3).
    """

    t: Array
    p: Array
    R: Array

    def __len__(self) -> int:
        return len(self.t)
