"""Trajectory alignment: SE(3) and Sim(3) (Umeyama, through evo) and position + yaw (4-DoF).

All functions return ``(R, t, s)`` such that ``p_gt ~= s * R @ p_est + t`` and
``R_gt ~= R @ R_est``; inputs are (N, 3) position arrays already associated in time.
"""

from __future__ import annotations

import numpy as np

from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array

ALIGNMENTS = ("se3", "sim3", "posyaw", "none")


def _check(p_est: Array, p_gt: Array, n_min: int) -> None:
    if p_est.shape != p_gt.shape or p_est.ndim != 2 or p_est.shape[1] != 3:
        raise VinkitError(f"alignment needs two (N, 3) arrays, got {p_est.shape} and {p_gt.shape}")
    if len(p_est) < n_min:
        raise VinkitError(f"alignment needs at least {n_min} associated poses, got {len(p_est)}")


def align_umeyama(p_est: Array, p_gt: Array, with_scale: bool) -> tuple[Array, Array, float]:
    """Least-squares SE(3) (or Sim(3) when ``with_scale``) alignment, Umeyama 1991 via evo."""
    from evo.core.geometry import umeyama_alignment

    _check(p_est, p_gt, 3)
    R, t, s = umeyama_alignment(p_est.T, p_gt.T, with_scale)
    return R, t, float(s)


def align_posyaw(p_est: Array, p_gt: Array) -> tuple[Array, Array, float]:
    """Least-squares alignment by a rotation about the world z axis (gravity) and a translation.

    The 4-DoF gauge of visual-inertial odometry: roll and pitch are observable (gravity), yaw and
    position are not. With centred points the optimal yaw is
    ``atan2(sum(x_e y_g - y_e x_g), sum(x_e x_g + y_e y_g))`` and the translation matches the
    centroids.
    """
    _check(p_est, p_gt, 2)
    mu_e, mu_g = p_est.mean(axis=0), p_gt.mean(axis=0)
    e, g = p_est - mu_e, p_gt - mu_g
    yaw = np.arctan2(np.sum(e[:, 0] * g[:, 1] - e[:, 1] * g[:, 0]),
                     np.sum(e[:, 0] * g[:, 0] + e[:, 1] * g[:, 1]))
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return R, mu_g - R @ mu_e, 1.0


def align(p_est: Array, p_gt: Array, method: str) -> tuple[Array, Array, float]:
    """Dispatch on ``method`` in :data:`ALIGNMENTS`."""
    if method == "se3":
        return align_umeyama(p_est, p_gt, with_scale=False)
    if method == "sim3":
        return align_umeyama(p_est, p_gt, with_scale=True)
    if method == "posyaw":
        return align_posyaw(p_est, p_gt)
    if method == "none":
        return np.eye(3), np.zeros(3), 1.0
    raise VinkitError(f"unknown alignment {method!r} (expected one of {', '.join(ALIGNMENTS)})")
