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


#: Below this RMS spread [m] of the reference path an alignment is not determined (a rig at rest:
#: the estimate's drift would set the rotation and the scale).
MIN_SPREAD_M = 0.05
#: Second over first principal spread below which a path is a line (rotation about it free).
MIN_PLANARITY = 1e-2


def check_determined(p_gt: Array, method: str) -> None:
    """Raise :class:`VinkitError` saying why when the reference path cannot determine ``method``:
    static or too short (RMS spread < :data:`MIN_SPREAD_M`; for ``posyaw`` in the horizontal
    plane), or a straight line for ``se3``/``sim3``."""
    if method == "none":
        return
    c = p_gt - p_gt.mean(axis=0)
    sv = np.linalg.svd(c[:, :2] if method == "posyaw" else c, compute_uv=False) / np.sqrt(max(len(c), 1))
    where = "horizontal " if method == "posyaw" else ""
    if sv[0] < MIN_SPREAD_M:
        raise VinkitError(f"the reference path's {where}RMS spread is {sv[0] * 100:.1f} cm (< "
                          f"{MIN_SPREAD_M * 100:.0f} cm: static or too short): a {method} alignment is not "
                          "determined; use --align none")
    if method != "posyaw" and sv[1] < MIN_PLANARITY * sv[0]:
        raise VinkitError(f"the reference path is a straight line (spreads {sv[0]:.3g} m and {sv[1]:.2g} m): "
                          f"the rotation about it is free, a {method} alignment is not determined; use "
                          "--align posyaw or none")


def align(p_est: Array, p_gt: Array, method: str) -> tuple[Array, Array, float]:
    """Dispatch on ``method`` in :data:`ALIGNMENTS` (after :func:`check_determined`)."""
    check_determined(np.asarray(p_gt, float), method)
    if method == "se3":
        return align_umeyama(p_est, p_gt, with_scale=False)
    if method == "sim3":
        return align_umeyama(p_est, p_gt, with_scale=True)
    if method == "posyaw":
        return align_posyaw(p_est, p_gt)
    if method == "none":
        return np.eye(3), np.zeros(3), 1.0
    raise VinkitError(f"unknown alignment {method!r} (expected one of {', '.join(ALIGNMENTS)})")
